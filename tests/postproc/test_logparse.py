"""The solver's own text files: fix ave/histo blocks (the peak wall overlap)."""
from postproc.logparse import histogram_peak

HISTO = """# Histogrammed data for fix peak_overlap
# TimeStep Number-of-bins Total-counts Missing-counts Min-value Max-value
# Bin Coord Count Count/Total
1000 3 0 0 1e+20 -1e+20
1 0.1 0 0
2 0.5 0 0
3 0.9 0 0
2000 3 30000 0 -0 0.0412
1 0.1 30000 1
2 0.5 0 0
3 0.9 0 0
3000 3 30000 0 -0 0.0177
1 0.1 30000 1
2 0.5 0 0
3 0.9 0 0
"""


def test_the_peak_is_the_largest_block_maximum_with_its_step():
    assert histogram_peak(HISTO) == (0.0412, 2000)


def test_blocks_without_any_value_give_no_peak():
    # the 1e20 / -1e20 sentinels of an empty block are not values, and bin rows have 4 columns
    assert histogram_peak(HISTO.split("2000 3")[0]) is None
    assert histogram_peak("") is None


def test_every_run_is_booked_to_its_phase():
    from postproc.logparse import parse_log

    loop = "Loop time of {t} on 1 procs for {n} steps with 30 atoms"
    text = "\n".join([loop.format(t=1.0, n=2000), "SIEVEPACK BATCH 1 OF 2",
                      loop.format(t=2.0, n=2000), "SIEVEPACK BATCH 2 OF 2",
                      loop.format(t=0.5, n=4463),                      # landing
                      loop.format(t=0.25, n=1000), "SIEVEPACK CHECK step 9463 S_c 0.5",
                      loop.format(t=0.25, n=1000), "SIEVEPACK CHECK step 10463 S_c 0.005",
                      "SIEVEPACK STABLE", loop.format(t=0.01, n=1),
                      "SIEVEPACK FINAL step 10464 spheres 60 S_c 0.005", "SIEVEPACK END"])
    ph = parse_log(text).phases
    assert ph["batches"] == {"wall_s": 3.0, "steps": 4000, "runs": 2}
    assert ph["landing"] == {"wall_s": 0.5, "steps": 4463, "runs": 1}
    assert ph["settling"] == {"wall_s": 0.5, "steps": 2000, "runs": 2}
    assert ph["final"]["steps"] == 1
    assert sum(p["steps"] for p in ph.values()) == 10464

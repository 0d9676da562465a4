"""The solver's own text files: fix ave/histo blocks (the peak wall overlap), run statistics per phase."""
import pytest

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
    assert {k: ph["batches"][k] for k in ("wall_s", "steps", "runs")} == {"wall_s": 3.0, "steps": 4000, "runs": 2}
    assert {k: ph["landing"][k] for k in ("wall_s", "steps", "runs")} == {"wall_s": 0.5, "steps": 4463, "runs": 1}
    assert {k: ph["settling"][k] for k in ("wall_s", "steps", "runs")} == {"wall_s": 0.5, "steps": 2000, "runs": 2}
    assert ph["final"]["steps"] == 1
    assert sum(p["steps"] for p in ph.values()) == 10464


LIGGGHTS_STATS = """Loop time of {t} on 1 procs for {n} steps with 30 atoms
Pair  time (%) = 0.25 (25)
Neigh time (%) = 0.125 (12.5)
Comm  time (%) = 0.0 (0)
Neighbor list builds = {b}
Dangerous builds = {d}"""
LAMMPS_STATS = """Loop time of {t} on 1 procs for {n} steps with 30 atoms
Section |  min time  |  avg time  |  max time  |%varavg| %total
Pair    | 0.2        | 0.25       | 0.3        |   0.0 | 25.0
Neigh   | 0.1        | 0.125      | 0.15       |   0.0 | 12.5
Modify  | 0.5        | 0.5        | 0.5        |   0.0 | 50.0
Neighbor list builds = {b}
Dangerous builds = {d}"""


@pytest.mark.parametrize("stats", [LIGGGHTS_STATS, LAMMPS_STATS], ids=["liggghts", "lammps"])
def test_builds_per_phase_undo_the_running_totals_of_runs_without_setup(stats):
    # Counters reset at a run's setup (pre yes: batches, final) and run on through pre-no runs:
    # landing and settling report totals since the last batch.
    from postproc.logparse import parse_log

    text = "\n".join([stats.format(t=1.0, n=2000, b=40, d=0), "SIEVEPACK BATCH 1 OF 2",
                      stats.format(t=1.0, n=2000, b=30, d=1), "SIEVEPACK BATCH 2 OF 2",
                      stats.format(t=0.5, n=4000, b=90, d=1),  # landing: 60 of its own
                      stats.format(t=0.25, n=1000, b=95, d=1), "SIEVEPACK CHECK step 9000 S_c 0.5",
                      stats.format(t=0.25, n=1000, b=97, d=3), "SIEVEPACK CHECK step 10000 S_c 0.005",
                      "SIEVEPACK STABLE", stats.format(t=0.01, n=1, b=0, d=0), "SIEVEPACK END"])
    ph = parse_log(text).phases
    assert [ph[p]["neighbor_builds"] for p in ("batches", "landing", "settling", "final")] == [70, 60, 7, 0]
    assert [ph[p]["dangerous_builds"] for p in ("batches", "landing", "settling")] == [1, 0, 2]
    assert ph["batches"]["pair_s"] == pytest.approx(0.5) and ph["settling"]["neigh_s"] == pytest.approx(0.25)
    assert ph["landing"]["modify_s"] == pytest.approx(0.5 if "Section" in stats else 0.0)

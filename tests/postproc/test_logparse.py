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

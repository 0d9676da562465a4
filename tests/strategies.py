"""Hypothesis strategies for random valid sieve tables."""
import numpy as np
from hypothesis import strategies as st

from gsd.table import table_from_records


@st.composite
def sieve_tables(draw, allow_fines=False):
    n = draw(st.integers(min_value=2, max_value=8))
    d0 = draw(st.floats(min_value=0.05, max_value=5.0))
    ratios = draw(st.lists(st.floats(min_value=1.2, max_value=4.0), min_size=n - 1, max_size=n - 1))
    sizes = d0 * np.cumprod([1.0] + ratios)
    sizes = sizes / max(1.0, sizes[-1] / 900.0)  # no sieve opens wider than 1 m (gsd.table refuses it)
    steps = draw(st.lists(st.floats(min_value=0.0, max_value=1.0), min_size=n - 1, max_size=n - 1))
    if sum(steps) == 0:
        steps[-1] = 1.0
    fines = draw(st.floats(min_value=0.0, max_value=30.0)) if allow_fines else 0.0
    cum = fines + (100.0 - fines) * np.concatenate([[0.0], np.cumsum(steps) / np.sum(steps)])
    cum[-1] = 100.0
    records = [{"size_mm": repr(float(s)), "passing": repr(float(p))} for s, p in zip(sizes, cum)]
    return table_from_records(records, "hypothesis")

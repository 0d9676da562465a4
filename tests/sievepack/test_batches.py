"""Pre-drawn batches (LAMMPS engine): overlap-free, inside the region, sizes by number fraction."""
import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from sievepack.batches import draw_batches, place_batch
from sievepack.errors import SievepackError


@settings(max_examples=25, deadline=None)
@given(seed=st.integers(0, 10_000), ratio=st.floats(1.0, 6.0), n=st.integers(1, 120))
def test_batches_are_overlap_free_and_inside_the_region(seed, ratio, n):
    radii = np.array([0.01 / ratio, 0.01])
    region = (0.01, 0.29, 0.01, 0.29, 0.5, 0.6)
    batches = draw_batches(n, 40, radii, [0.7, 0.3], region, seed)
    assert sum(len(t) for t, _ in batches) == n
    assert all(len(t) == 40 for t, _ in batches[:-1])
    for types, centres in batches:
        r = radii[types]
        lo, hi = np.array(region[0::2]), np.array(region[1::2])
        assert np.all(centres - r[:, None] >= lo - 1e-12) and np.all(centres + r[:, None] <= hi + 1e-12)
        gap = np.linalg.norm(centres[:, None] - centres[None], axis=2) - (r[:, None] + r[None])
        np.fill_diagonal(gap, 1.0)
        assert gap.min() >= 0.0


def test_class_shares_follow_the_number_fractions():
    types = np.concatenate([t for t, _ in draw_batches(4000, 500, [0.002, 0.004], [0.8, 0.2],
                                                        (0, 0.5, 0, 0.5, 1.0, 1.2), 7)])
    assert np.mean(types == 0) == pytest.approx(0.8, abs=0.02)


def test_a_region_too_full_is_refused_with_advice():
    rng = np.random.default_rng(0)
    with pytest.raises(SievepackError, match="lower insertion.volume_fraction"):
        place_batch(np.full(200, 0.01), (0, 0.1, 0, 0.1, 0, 0.1), rng, max_attempts=50)

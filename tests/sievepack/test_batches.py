"""Pre-drawn batches (both engines): overlap-free, inside the region, exactly the planned class counts."""
import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from gsd.counts import batch_counts
from sievepack.batches import place_batch, place_batches
from sievepack.errors import SievepackError


@settings(max_examples=25, deadline=None)
@given(seed=st.integers(0, 10_000), ratio=st.floats(1.0, 6.0), n=st.integers(1, 120))
def test_batches_are_overlap_free_and_inside_the_region(seed, ratio, n):
    radii = np.array([0.01 / ratio, 0.01])
    region = (0.01, 0.29, 0.01, 0.29, 0.5, 0.6)
    fine = int(round(0.7 * n))
    sizes = [40] * (n // 40) + ([n % 40] if n % 40 else [])
    batches = place_batches(batch_counts([fine, n - fine], sizes), radii, region, seed)
    assert [len(t) for t, _ in batches] == sizes
    for types, centres in batches:
        r = radii[types]
        lo, hi = np.array(region[0::2]), np.array(region[1::2])
        assert np.all(centres - r[:, None] >= lo - 1e-12) and np.all(centres + r[:, None] <= hi + 1e-12)
        gap = np.linalg.norm(centres[:, None] - centres[None], axis=2) - (r[:, None] + r[None])
        np.fill_diagonal(gap, 1.0)
        assert gap.min() >= 0.0


def test_every_batch_holds_exactly_its_planned_classes():
    plan = batch_counts([3200, 790, 10], [500] * 8)
    batches = place_batches(plan, [0.002, 0.004, 0.008], (0, 0.5, 0, 0.5, 1.0, 1.2), 7)
    for row, (types, _) in zip(plan, batches):
        assert np.bincount(types, minlength=3).tolist() == row.tolist()


def test_a_region_too_full_is_refused_with_advice():
    rng = np.random.default_rng(0)
    with pytest.raises(SievepackError, match="lower insertion.volume_fraction"):
        place_batch(np.full(200, 0.01), (0, 0.1, 0, 0.1, 0, 0.1), rng, max_attempts=50)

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


def test_a_batch_released_early_keeps_clear_of_the_falling_ones():
    # Batches 0.05 s apart in a region they need 0.14 s to leave: each new one must avoid where
    # the earlier spheres are at its release, and the columns below them (they fall faster).
    radii = np.array([0.004, 0.01])
    region = (0.01, 0.29, 0.01, 0.29, 0.5, 0.6)
    interval, accel = 0.05, 9.81 * 0.8
    plan = batch_counts([300, 100], [50] * 8)
    batches = place_batches(plan, radii, region, 3, interval, accel)
    for b, (types, centres) in enumerate(batches):
        r = radii[types]
        for back in range(1, b + 1):
            t_prev, c_prev = batches[b - back]
            z_prev = c_prev[:, 2] - 0.5 * accel * (back * interval) ** 2
            r_prev = radii[t_prev]
            reach = r[:, None] + r_prev[None]
            horiz = np.hypot(centres[:, None, 0] - c_prev[None, :, 0], centres[:, None, 1] - c_prev[None, :, 1])
            above = z_prev[None] > centres[:, None, 2] - reach
            still_in = z_prev + r_prev > region[4]
            assert not np.any((horiz < reach) & above & still_in[None])


def test_without_room_for_the_next_batch_the_placement_says_so():
    with pytest.raises(SievepackError, match="clear of the earlier batches still in the region"):
        place_batches(batch_counts([400], [20] * 20), [0.01], (0.0, 0.1, 0.0, 0.1, 0.5, 0.6), 1, 0.001)

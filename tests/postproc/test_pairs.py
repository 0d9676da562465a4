"""The one neighbour search: every pair within a factor of its radii sum, open or periodic, any size ratio."""
import numpy as np
import pytest

from postproc.pairs import pairs_within, radius_classes


def _brute(pos, r, factor, lengths=None):
    d = pos[None, :, :] - pos[:, None, :]
    if lengths is not None:
        for a, length in enumerate(lengths):
            d[..., a] -= np.round(d[..., a] / length) * length
    dist = np.linalg.norm(d, axis=2)
    i, j = np.nonzero(np.triu(dist <= factor * (r[:, None] + r[None, :]), k=1))
    return set(zip(i.tolist(), j.tolist()))


@pytest.mark.parametrize("ratio", [1.0, 3.0, 16.0, 40.0])
@pytest.mark.parametrize("lengths", [None, (1.0, 0.7)])
def test_pairs_are_exactly_those_within_the_factor_of_the_radii_sum(ratio, lengths):
    rng = np.random.default_rng(int(ratio))
    n = 400
    r = 0.01 * ratio ** rng.uniform(0, 1, n)
    pos = rng.uniform(0, 1, (n, 3)) * [1.0, 0.7, 0.5]
    i, j, vec = pairs_within(pos, r, 1.2, lengths)
    assert set(zip(i.tolist(), j.tolist())) == _brute(pos, r, 1.2, lengths)
    assert np.all(i < j)
    want = pos[j] - pos[i]
    if lengths is not None:
        want[:, :2] -= np.round(want[:, :2] / lengths) * lengths
    assert np.allclose(vec, want)


def test_radius_classes_hold_every_sphere_once_within_a_factor_of_two():
    r = np.array([1.0, 1.9, 2.0, 3.9, 4.0, 16.0, 1.0])
    groups = radius_classes(r)
    assert sorted(np.concatenate(groups).tolist()) == list(range(len(r)))
    assert all(r[g].max() < 2 * r[g].min() for g in groups)

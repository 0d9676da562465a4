"""Whole-sphere counts per class: every class present, the grading as close as integers allow, batches graded too."""
import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from gsd.counts import batch_counts, class_counts, largest_remainder, passing_bound_pp, passing_error, smallest_n
from gsd.errors import GsdInputError


@st.composite
def gradings(draw):
    k = draw(st.integers(1, 12))
    m = np.array(draw(st.lists(st.floats(0.01, 1.0), min_size=k, max_size=k)))
    d = np.cumsum(draw(st.lists(st.floats(0.05, 2.0), min_size=k, max_size=k)))  # ascending diameters
    return m / m.sum(), d ** 3


@settings(max_examples=80, deadline=None)
@given(g=gradings(), n=st.integers(12, 5000))
def test_counts_add_up_keep_every_class_and_beat_plain_rounding(g, n):
    m, w = g
    c = class_counts(m, w, n)
    assert c.sum() == n and np.all(c >= 1)
    # Rounding the expected number of each class is the obvious alternative; the counts must not be worse.
    naive = np.maximum(largest_remainder(m / w / np.sum(m / w) * n, n), 1)
    if naive.sum() == n:
        assert passing_error(c, w, m) <= passing_error(naive, w, m) + 1e-12


def test_error_at_a_boundary_is_within_a_sphere_of_its_class():
    m, w = np.array([0.2, 0.3, 0.3, 0.2]), np.array([0.3, 0.6, 1.2, 2.4]) ** 3
    for n in (50, 500, 5000):
        c = class_counts(m, w, n)
        total = np.sum(c * w)
        assert passing_error(c, w, m) <= w.max() / total


def test_fewer_spheres_than_classes_is_refused():
    with pytest.raises(GsdInputError, match="cannot hold all 3 size classes"):
        class_counts([0.2, 0.3, 0.5], [1.0, 8.0, 27.0], 2)


def test_smallest_n_meets_the_tolerance_and_one_less_does_not():
    m, w = np.array([0.2, 0.3, 0.3, 0.2]), np.array([0.3, 0.6, 1.2, 2.4]) ** 3
    for tol in (5.0, 1.0, 0.3):
        n = smallest_n(m, w, tol)
        assert passing_bound_pp(m, w, n) <= tol < passing_bound_pp(m, w, n - 1)


def test_wider_gradings_need_more_spheres():
    m = np.array([0.25, 0.25, 0.25, 0.25])
    narrow = smallest_n(m, np.array([1.0, 1.2, 1.4, 1.6]) ** 3, 1.0)
    wide = smallest_n(m, np.array([1.0, 3.0, 9.0, 27.0]) ** 3, 1.0)
    assert wide > 10 * narrow


@settings(max_examples=50, deadline=None)
@given(counts=st.lists(st.integers(0, 300), min_size=1, max_size=8).filter(lambda c: sum(c) > 0),
       batch=st.integers(1, 200))
def test_batches_hold_the_counts_and_every_prefix_keeps_the_shares(counts, batch):
    counts = np.array(counts)
    n = int(counts.sum())
    sizes = [batch] * (n // batch) + ([n % batch] if n % batch else [])
    per = batch_counts(counts, sizes)
    assert per.sum(axis=1).tolist() == sizes and per.sum(axis=0).tolist() == counts.tolist()
    done = np.cumsum(sizes)
    lag = np.abs(np.cumsum(per, axis=0) - np.outer(done, counts / n))
    # Greedy largest-deficit filling keeps each class within about one sphere of its share (1.04 seen at worst).
    assert lag.max() < 1.5


def _slot_by_slot(counts, sizes):
    """The rule as batch_counts states it, one slot at a time: the class furthest behind its share."""
    counts = np.asarray(counts, np.int64)
    share, placed, done = counts / counts.sum(), np.zeros(len(counts), np.int64), 0
    out = np.zeros((len(sizes), len(counts)), np.int64)
    for b, size in enumerate(sizes):
        done += size
        for _ in range(size):
            k = int(np.argmax(np.where(placed < counts, share * done - placed + np.arange(len(counts)) * 1e-9, -np.inf)))
            placed[k] += 1
            out[b, k] += 1
    return out


@settings(max_examples=60, deadline=None)
@given(counts=st.lists(st.integers(0, 60), min_size=1, max_size=14).filter(lambda c: sum(c) > 0),
       cuts=st.lists(st.floats(0, 1), max_size=10))
def test_batches_are_filled_as_slot_by_slot_and_exact_ties_go_alike(counts, cuts):
    # one sort per batch must give the slot loop's counts exactly: they are in every deck, whose digest
    # decides whether a study's committed record still stands (equal counts make exact ties)
    n = sum(counts)
    edges = sorted({0, n, *(int(c * n) for c in cuts)})
    sizes = np.diff(edges).tolist()
    assert batch_counts(counts, sizes).tolist() == _slot_by_slot(counts, sizes).tolist()
    assert batch_counts([7] * len(counts), [len(counts)] * 7).tolist() == \
        _slot_by_slot([7] * len(counts), [len(counts)] * 7).tolist()


def test_a_rare_coarse_class_is_not_left_to_the_last_batch():
    # Three coarse spheres over ten batches: one each third, the first in batch 2 (shares 0.6, 0.9 before it).
    per = batch_counts([900, 97, 3], [100] * 10)
    assert np.flatnonzero(per[:, 2]).tolist() == [1, 4, 8]

"""Integer sphere counts per size class that keep a grading, and what integers cost in accuracy (pure maths).

A specimen of N spheres can only approximate mass shares m_k with whole spheres of mass w_k
(kg or any unit: only ratios matter). :func:`class_counts` picks the counts whose
cumulative mass passing is closest to the target's at every class boundary, with every
class present; :func:`passing_bound_pp` is the resulting worst error of mass passing in
percentage points (pp). Where the class boundaries are the sieves (K classes never
straddling a sieve), that is the error at the sieves of every specimen made with these
counts: it is exact, not a statistical estimate. :func:`smallest_n` is the N a tolerance needs,
and :func:`batch_counts` shares the counts out over deposition batches.
"""
from __future__ import annotations

import functools

import numpy as np

from gsd.errors import GsdInputError

MAX_N = 10 ** 8
FULL_SEARCH_CLASSES = 30  # up to this many classes every move is tried (a sieve stack has fewer)
MOVE_REACH = 4
MAX_IMPROVE_CLASSES = 60  # more classes than a sieve stack has: the moves would cost seconds
MAX_MOVES = 200  # single-sphere moves after error diffusion; each lowers the worst error a little


def passing_error(counts: np.ndarray, w: np.ndarray, m: np.ndarray) -> float:
    """Worst |achieved - target| cumulative mass share over the class boundaries (fraction, not pp)."""
    mass = counts * w
    total = mass.sum()
    if total <= 0:
        return float("inf")
    return float(np.abs(np.cumsum(mass / total - m)).max())


def class_counts(m, w, n: int) -> np.ndarray:
    """Counts c_k (sum ``n``) for mass shares ``m`` and unit masses ``w``: every class with m_k > 0 gets a sphere.

    Error diffusion along the classes: for a total mass M, class k gets the whole number of
    spheres that brings the cumulative mass closest to the target's cumulative share of M,
    so each boundary is off by at most half a sphere of its class. M is found by bisection
    so the counts add up to n; single-sphere moves between classes then lower the worst
    cumulative error further while any does (also from the rounded expected numbers, keeping
    the better of the two), each class staying within a factor 2 of its
    expected number (n m_k/w_k normalised): a specimen too small for its grading keeps the
    grading's number distribution rather than trading its fines for a better mass fit.
    """
    m = np.asarray(m, float)
    w = np.asarray(w, float)
    m = m / m.sum()
    live = m > 0
    n_live = int(live.sum())
    if n < n_live:
        raise GsdInputError(f"{n} spheres cannot hold all {n_live} size classes; use at least {n_live}")
    target = np.cumsum(m)

    def diffuse(total_mass: float) -> np.ndarray:
        c = np.zeros(len(m), np.int64)
        acc = 0.0
        for k in range(len(m)):
            if live[k]:
                c[k] = max(1, int(np.rint((target[k] * total_mass - acc) / w[k])))
                acc += c[k] * w[k]
        return c

    lo_m, hi_m = 0.0, float(n * w[live].max())
    for _ in range(100):
        mid = 0.5 * (lo_m + hi_m)
        if diffuse(mid).sum() < n:
            lo_m = mid
        else:
            hi_m = mid
    counts = diffuse(hi_m)
    expected = np.where(live, m / w, 0.0)
    expected *= n / expected.sum()
    lo = np.where(live, np.maximum(1, np.floor(expected / 2)), 0).astype(np.int64)
    hi = np.where(live, np.maximum(1, np.ceil(2 * expected)), 0).astype(np.int64)
    if lo.sum() > n:  # too few spheres for the factor-2 band: only "every class present" is kept
        lo = live.astype(np.int64)
    if hi.sum() < n:
        hi = np.where(live, n, 0).astype(np.int64)
    # Single-sphere moves can stop in a local optimum, so the rounded expected numbers are a second start.
    starts = [counts, largest_remainder(expected, n)]
    best = None
    for c in starts:
        c = np.clip(c, lo, hi)
        while c.sum() > n:
            c[_best_step(c, w, m, live & (c > lo), -1)] -= 1
        while c.sum() < n:
            c[_best_step(c, w, m, live & (c < hi), +1)] += 1
        c = _improve(c, w, m, live, lo, hi)
        if best is None or passing_error(c, w, m) < passing_error(best, w, m):
            best = c
    return best


def _errors_after(counts: np.ndarray, w: np.ndarray, m: np.ndarray, delta: np.ndarray) -> np.ndarray:
    """Worst cumulative error for each row of count changes ``delta`` (moves x classes)."""
    mass = (counts + delta) * w
    total = mass.sum(axis=1, keepdims=True)
    return np.abs(np.cumsum(mass / total, axis=1) - np.cumsum(m)).max(axis=1)


def _best_step(counts, w, m, allowed, step) -> int:
    delta = np.eye(len(counts), dtype=np.int64) * step
    errs = np.where(allowed, _errors_after(counts, w, m, delta), np.inf)
    return int(np.argmin(errs))


def _improve(counts: np.ndarray, w: np.ndarray, m: np.ndarray, live: np.ndarray, lo: np.ndarray,
             hi: np.ndarray) -> np.ndarray:
    """Single-sphere moves i -> j (counts kept within [lo, hi]) while one lowers the worst error."""
    k = len(counts)
    if k > MAX_IMPROVE_CLASSES:  # error diffusion alone is within half a sphere at every boundary
        return counts
    src, dst = np.meshgrid(np.arange(k), np.arange(k), indexing="ij")
    src, dst = src.ravel(), dst.ravel()
    # Beyond FULL_SEARCH_CLASSES, moves between nearby classes only (within MOVE_REACH): they shift the
    # passing curve locally, and they keep the search linear in K for tables of up to 200 sieves.
    reach = k if k <= FULL_SEARCH_CLASSES else MOVE_REACH
    pairs = (src != dst) & live[src] & live[dst] & (np.abs(src - dst) <= reach)
    src, dst = src[pairs], dst[pairs]
    delta = np.zeros((len(src), k), np.int64)
    delta[np.arange(len(src)), src] -= 1
    delta[np.arange(len(src)), dst] += 1
    best = passing_error(counts, w, m)
    for _ in range(20 * k if k <= FULL_SEARCH_CLASSES else MAX_MOVES):
        ok = (counts[src] > lo[src]) & (counts[dst] < hi[dst])
        errs = np.where(ok, _errors_after(counts, w, m, delta), np.inf)
        i = int(np.argmin(errs)) if len(errs) else 0
        if not len(errs) or errs[i] >= best - 1e-15:
            break
        best = float(errs[i])
        counts = counts + delta[i]
    return counts


def passing_bound_pp(m, w, n: int, retained_percent: float = 100.0) -> float:
    """Worst mass-passing error (pp of the whole soil) of the best ``n``-sphere counts.

    ``retained_percent`` is the share of the soil the classes stand for (100 minus the fines
    passing the finest sieve), so the error is in points of the table's own percentages.
    """
    m = np.asarray(m, float)
    w = np.asarray(w, float)
    return passing_error(class_counts(m, w, n), w, m / m.sum()) * retained_percent


def smallest_n(m, w, tolerance_pp: float, retained_percent: float = 100.0) -> int:
    """The smallest N found whose :func:`passing_bound_pp` is within ``tolerance_pp``.

    The bound falls roughly as 1/N but not monotonically (integers), so N is found by
    doubling and then bisection: the N returned meets the tolerance, and N - 1 does not.
    About 20 class_counts searches (a second on a graded table): every plan of a scene under its
    tolerance asks, so the answer is kept per grading for the process (a pure function of its inputs).
    """
    if not tolerance_pp > 0:
        raise GsdInputError(f"tolerance must be a positive number of percentage points, got {tolerance_pp:g}")
    m, w = np.ascontiguousarray(m, float), np.ascontiguousarray(w, float)
    return _smallest_n(m.tobytes(), w.tobytes(), float(tolerance_pp), float(retained_percent))


@functools.lru_cache(maxsize=256)
def _smallest_n(m_bytes: bytes, w_bytes: bytes, tolerance_pp: float, retained_percent: float) -> int:
    m, w = np.frombuffer(m_bytes), np.frombuffer(w_bytes)
    lo = int((np.asarray(m) > 0).sum())
    if passing_bound_pp(m, w, lo, retained_percent) <= tolerance_pp:
        return lo
    hi = lo
    while passing_bound_pp(m, w, hi, retained_percent) > tolerance_pp:
        lo, hi = hi, hi * 2
        if hi > MAX_N:
            raise GsdInputError(f"no specimen of up to {MAX_N:.0e} spheres meets {tolerance_pp:g} pp at the sieves")
    while hi - lo > 1:
        mid = (lo + hi) // 2
        if passing_bound_pp(m, w, mid, retained_percent) <= tolerance_pp:
            hi = mid
        else:
            lo = mid
    return hi


def largest_remainder(target, n: int) -> np.ndarray:
    """Integers summing to ``n`` nearest to the real ``target`` counts (largest remainder, ties to the first)."""
    target = np.asarray(target, float)
    counts = np.floor(target).astype(np.int64)
    order = np.argsort(-(target - counts), kind="stable")
    counts[order[: n - int(counts.sum())]] += 1
    return counts


def batch_counts(counts, batch_sizes) -> np.ndarray:
    """Per-batch class counts (batches x classes): batch b holds batch_sizes[b] spheres, class k sums to counts[k].

    Every prefix of batches is graded as closely as integers allow: each slot of a batch goes
    to the class furthest behind its share of the spheres inserted so far, ties to the larger
    class (classes are ascending in size), so coarse spheres are never left for the end. After
    any batch every class is within about one sphere of its share (1.04 at worst in tests).

    Slot by slot, class k's j-th sphere of a batch has deficit share_k done - (placed_k + j) (plus a
    tie-break), falling by one with each sphere it gets, so filling the slots one at a time takes the
    batch's largest deficits of all classes in turn: a batch is filled by one sort of its candidates
    (largest first, the lower class first on an exact tie, as a slot-by-slot argmax would), the same
    counts in a few milliseconds where the slot loop took 80 ms at 7700 spheres.
    """
    counts = np.asarray(counts, np.int64)
    sizes = np.asarray(batch_sizes, np.int64)
    n = int(counts.sum())
    if int(sizes.sum()) != n:
        raise ValueError(f"batch sizes add up to {int(sizes.sum())}, the class counts to {n}")
    share = counts / n
    placed = np.zeros(len(counts), np.int64)
    out = np.zeros((len(sizes), len(counts)), np.int64)
    done = 0
    tie = np.arange(len(counts)) * 1e-9  # prefer the larger class on equal deficit
    classes = np.arange(len(counts))
    for b, size in enumerate(sizes):
        size = int(size)
        done += size
        if size == 0:
            continue
        # each class's candidates: its next min(size, what is left of it) spheres, by deficit
        j = np.arange(size)[None, :]
        room = j < (counts - placed)[:, None]
        deficit = (share * done)[:, None] - (placed[:, None] + j) + tie[:, None]
        values, owner = deficit[room], np.broadcast_to(classes[:, None], room.shape)[room]
        taken = owner[np.lexsort((owner, -values))[:size]]
        got = np.bincount(taken, minlength=len(counts))
        placed += got
        out[b] = got
    return out

"""Sampling sphere diameters from a sieve table (Eq. 11 of the paper).

Eq. 11 picks the interval whose cumulative number percent brackets 100 RAN_i and
interpolates the diameter linearly inside it, i.e. the diameter is uniform inside the
interval. ``uniform-mass`` instead spreads diameters with density proportional to d^-3.
"""
from __future__ import annotations

import numpy as np

from gsd.convert import mean_cubed_diameter, number_fractions, within_shape
from gsd.errors import GsdInputError
from gsd.table import SieveTable


def _inverse_cdf(u: np.ndarray, lo: np.ndarray, hi: np.ndarray, shape: str) -> np.ndarray:
    """Diameter at within-interval number quantile ``u`` (0-1)."""
    if shape == "uniform":
        return lo + u * (hi - lo)
    a, b = lo ** -2.0, hi ** -2.0
    return (a - u * (a - b)) ** -0.5


def sample_diameters(table: SieveTable, n: int, rng: np.random.Generator | int,
                     rule: str = "uniform-diameter") -> np.ndarray:
    """``n`` random diameters (m) per Eq. 11, with a seeded numpy Generator (or a seed)."""
    if n < 0:
        raise GsdInputError(f"number of spheres must be >= 0, got {n}")
    rng = np.random.default_rng(rng)
    frac = number_fractions(table, rule)
    cum = np.cumsum(frac)
    cum[-1] = 1.0
    u = rng.random(n)
    k = np.searchsorted(cum, u, side="right")
    k = np.minimum(k, len(frac) - 1)
    start = np.concatenate([[0.0], cum[:-1]])
    # Within-interval quantile, as Eq. 11's (100 RAN - P1) / (P2 - P1).
    within = (u - start[k]) / frac[k]
    lo, hi = table.sizes_m[:-1][k], table.sizes_m[1:][k]
    return _inverse_cdf(np.clip(within, 0.0, 1.0), lo, hi, within_shape(rule))


def stratified_counts(table: SieveTable, n: int, rule: str = "uniform-diameter") -> np.ndarray:
    """Integer sphere counts per interval whose mass shares are as close to the table's as integers allow.

    Counts are c_k = round(m_k M / w_k) for a total mass M chosen so the counts add up to
    n (w_k = expected mass of one sphere of interval k), then single-sphere moves that
    lower the worst relative mass-share error are applied until none helps.
    """
    if n < 1:
        raise GsdInputError(f"a stratified sample needs at least 1 sphere, got {n}")
    m = table.interval_mass_fractions
    w = mean_cubed_diameter(table.sizes_m[:-1], table.sizes_m[1:], rule)
    live = m > 0
    if rule == "paper":
        # The paper's counts are defined by its number column, not by mass.
        return _largest_remainder(number_fractions(table, rule) * n, n)
    lo_m, hi_m = 0.0, n * w[live].max() * 2.0
    for _ in range(200):
        mid = 0.5 * (lo_m + hi_m)
        total = np.rint(np.where(live, m * mid / w, 0.0)).sum()
        if total < n:
            lo_m = mid
        else:
            hi_m = mid
    counts = np.rint(np.where(live, m * hi_m / w, 0.0)).astype(np.int64)
    while counts.sum() > n:
        counts[np.argmin(np.where(counts > 0, _share_error(counts, w, m, -1), np.inf))] -= 1
    while counts.sum() < n:
        counts[np.argmin(np.where(live, _share_error(counts, w, m, +1), np.inf))] += 1
    return _improve(counts, w, m, live)


def _worst(counts: np.ndarray, w: np.ndarray, m: np.ndarray) -> float:
    mass = counts * w
    return float(np.abs(mass / mass.sum() - m).max())


def _improve(counts: np.ndarray, w: np.ndarray, m: np.ndarray, live: np.ndarray) -> np.ndarray:
    """Move single spheres between intervals while that lowers the worst mass-share error."""
    best = _worst(counts, w, m)
    idx = np.flatnonzero(live)
    for _ in range(20 * len(idx)):
        move = None
        for i in idx:
            if counts[i] == 0:
                continue
            for j in idx:
                if i == j:
                    continue
                counts[i] -= 1
                counts[j] += 1
                err = _worst(counts, w, m)
                counts[i] += 1
                counts[j] -= 1
                if err < best - 1e-15:
                    best, move = err, (i, j)
        if move is None:
            break
        counts[move[0]] -= 1
        counts[move[1]] += 1
    return counts


def _share_error(counts: np.ndarray, w: np.ndarray, m: np.ndarray, step: int) -> np.ndarray:
    """Worst |mass share - target| after adding ``step`` spheres to each interval in turn."""
    out = np.empty(len(counts))
    for k in range(len(counts)):
        c = counts.copy()
        c[k] += step
        mass = c * w
        out[k] = np.abs(mass / mass.sum() - m).max() if mass.sum() > 0 else np.inf
    return out


def _largest_remainder(target: np.ndarray, n: int) -> np.ndarray:
    counts = np.floor(target).astype(np.int64)
    rest = n - counts.sum()
    order = np.argsort(-(target - counts), kind="stable")
    counts[order[:rest]] += 1
    return counts


def stratified_diameters(table: SieveTable, n: int, rng: np.random.Generator | int,
                         rule: str = "uniform-diameter") -> tuple[np.ndarray, float]:
    """``n`` diameters with per-interval counts from :func:`stratified_counts`.

    Inside each interval the spheres sit at jittered quantiles ((i + U_i) / c_k), so the
    sample's mean d^3 tracks the interval's. Returns the diameters in random order and the
    worst deviation, in percentage points, between an interval's achieved and target mass share.
    """
    rng = np.random.default_rng(rng)
    counts = stratified_counts(table, n, rule)
    shape = within_shape(rule)
    parts, mass = [], []
    for k, c in enumerate(counts):
        if c == 0:
            mass.append(0.0)
            continue
        u = (np.arange(c) + rng.random(c)) / c
        d = _inverse_cdf(u, table.sizes_m[k], table.sizes_m[k + 1], shape)
        parts.append(d)
        mass.append(float(np.sum(d ** 3)))
    d = np.concatenate(parts)
    rng.shuffle(d)
    mass_a = np.asarray(mass)
    worst = float(np.abs(mass_a / mass_a.sum() - table.interval_mass_fractions).max() * 100.0)
    return d, worst

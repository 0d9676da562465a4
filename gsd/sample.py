"""Sampling sphere diameters from a sieve table (Eq. 11 of the paper).

Eq. 11 picks the interval whose cumulative number percent brackets 100 RAN_i and
interpolates the diameter linearly inside it, i.e. the diameter is uniform inside the
interval. ``uniform-mass`` instead spreads diameters with density proportional to d^-3.
"""
from __future__ import annotations

import numpy as np

from gsd.convert import mean_cubed_diameter, number_fractions, within_shape
from gsd.counts import class_counts, largest_remainder, passing_bound_pp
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
    """Integer sphere counts per interval whose mass passing at the sieves is as close to the table's as integers allow.

    :func:`gsd.counts.class_counts` with one class per interval, whose sphere mass is the
    interval's expected one (E[d^3] under ``rule``); empty intervals get no sphere.
    The ``paper`` rule's counts are its number column, rounded by largest remainder.
    """
    if n < 1:
        raise GsdInputError(f"a stratified sample needs at least 1 sphere, got {n}")
    if rule == "paper":
        return largest_remainder(number_fractions(table, rule) * n, n)
    m = table.interval_mass_fractions
    counts = np.zeros(len(m), np.int64)
    live = m > 0
    counts[live] = class_counts(m[live], _interval_masses(table, rule)[live], n)
    return counts


def _interval_masses(table: SieveTable, rule: str) -> np.ndarray:
    return mean_cubed_diameter(table.sizes_m[:-1], table.sizes_m[1:], rule)


def count_bound_pp(table: SieveTable, n: int, rule: str = "uniform-diameter") -> float:
    """Worst mass-passing error at the sieves (pp) that ``n`` whole spheres allow, at expected sphere masses."""
    m = table.interval_mass_fractions
    live = m > 0
    return passing_bound_pp(m[live], _interval_masses(table, rule)[live], n, 100.0 - table.fines_percent)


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

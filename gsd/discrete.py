"""Discretising a sieve curve into K size classes that LIGGGHTS can insert.

LIGGGHTS inserts from a discrete distribution (``fix particletemplate/sphere`` per
class, one ``fix particledistribution/discrete/numberbased``). Each class j stands for a
bin of diameters [a_j, b_j]: its mass fraction is the bin's mass under the continuous
target, and its diameter is the bin's mass-equivalent diameter d_j = (E[d^3 | bin])^(1/3),
so the class keeps both the bin's number and its mass. When K is at least the number of
non-empty sieve intervals the bins never straddle a sieve, so the discrete curve passes
exactly the target percentage at every sieve; inside an interval it is a staircase, and
its largest vertical distance from the continuous target curve is the *sup deviation*.
"""
from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from gsd.convert import check_rule
from gsd.counts import class_counts, passing_error, smallest_n
from gsd.curve import TargetCurve, mass_quantile
from gsd.errors import GsdInputError
from gsd.table import SieveTable

MAX_CLASSES = 40  # per-type-pair property matrices grow as K^2 in the deck


@dataclass(frozen=True)
class Discretisation:
    """K size classes. Arrays are per class, ascending in diameter; class j is atom type j + 1.

    diameters_m : class diameters, metres.
    mass_weights : mass fraction of each class (sum 1).
    number_weights : number fraction of each class (sum 1).
    deviation_at_sieves_pp : |discrete - target| mass passing at each sieve, percentage points.
    sup_deviation_pp : largest |discrete - target| mass passing over all sizes, percentage points.
    """

    diameters_m: np.ndarray
    mass_weights: np.ndarray
    number_weights: np.ndarray
    rule: str
    sieve_sizes_m: np.ndarray
    deviation_at_sieves_pp: np.ndarray
    sup_deviation_pp: float

    @property
    def k(self) -> int:
        return len(self.diameters_m)

    @property
    def radii_m(self) -> np.ndarray:
        return self.diameters_m / 2.0

    @property
    def atom_types(self) -> np.ndarray:
        return np.arange(1, self.k + 1)

    def counts(self, n: int) -> np.ndarray:
        """Whole spheres per class for an n-sphere specimen (gsd.counts.class_counts)."""
        return class_counts(self.mass_weights, self.diameters_m ** 3, n)

    def count_error_pp(self, counts: np.ndarray, retained_percent: float) -> float:
        """Worst mass-passing error at the class boundaries that these whole-sphere counts make, pp."""
        return passing_error(np.asarray(counts), self.diameters_m ** 3, self.mass_weights) * retained_percent

    def bound_at_sieves_pp(self, n: int, retained_percent: float) -> float:
        """What an n-sphere run of these classes can be off by at the sieves: classes plus whole spheres, pp."""
        return float(self.deviation_at_sieves_pp.max()) + self.count_error_pp(self.counts(n), retained_percent)

    def n_for(self, tolerance_pp: float, retained_percent: float) -> int | None:
        """The smallest N whose run meets ``tolerance_pp`` at the sieves; None if the classes alone miss it."""
        disc_pp = float(self.deviation_at_sieves_pp.max())
        if tolerance_pp <= disc_pp:
            return None
        return smallest_n(self.mass_weights, self.diameters_m ** 3, tolerance_pp - disc_pp, retained_percent)

    def report(self) -> dict:
        return {
            "classes": self.k, "rule": self.rule,
            "max_deviation_at_sieves_pp": float(self.deviation_at_sieves_pp.max()),
            "sup_deviation_pp": self.sup_deviation_pp,
            "class_table": [
                {"atom_type": int(t), "radius_m": float(r), "mass_fraction": float(mw), "number_fraction": float(nw)}
                for t, r, mw, nw in zip(self.atom_types, self.radii_m, self.mass_weights, self.number_weights)
            ],
        }


def _edges(curve: TargetCurve, k: int) -> np.ndarray:
    n_live = len(curve.live)
    if k < n_live:
        return np.array([curve.mass_quantile(j / k) for j in range(k + 1)])
    # At least one class per non-empty interval, the rest shared out by mass (largest remainder).
    share = curve.m[curve.live] * (k - n_live)
    extra = np.floor(share).astype(int)
    order = np.argsort(-(share - extra), kind="stable")
    extra[order[: (k - n_live) - extra.sum()]] += 1
    edges = [curve.lo[curve.live[0]]]
    for idx, kk in enumerate(curve.live):
        parts = 1 + extra[idx]
        if edges[-1] < curve.lo[kk]:  # skip an empty interval between two live ones
            edges.append(curve.lo[kk])
        for j in range(1, parts + 1):
            edges.append(float(mass_quantile(j / parts, curve.lo[kk], curve.hi[kk], curve.shape)))
    return np.asarray(edges)


def discretise(table: SieveTable, k: int, rule: str = "uniform-diameter") -> Discretisation:
    """K classes approximating ``table`` (see the module docstring for how they are chosen)."""
    check_rule(rule)
    if not 1 <= k <= MAX_CLASSES:
        raise GsdInputError(f"number of size classes must be 1..{MAX_CLASSES}, got {k}")
    curve = TargetCurve(table, rule)
    edges = _edges(curve, k)
    mass, number = [], []
    for a, b in zip(edges[:-1], edges[1:]):
        mb = curve.mass_below(b) - curve.mass_below(a)
        nb = curve.number_between(a, b)
        if mb > 0 and nb > 0:  # bins over an empty interval hold nothing
            mass.append(mb)
            number.append(nb)
    mass_a, number_a = np.asarray(mass), np.asarray(number)
    diam = np.cbrt(mass_a / number_a)
    mass_a /= mass_a.sum()
    number_a /= number_a.sum()

    scale = (100.0 - table.fines_percent) / 100.0
    cum = np.concatenate([[0.0], np.cumsum(mass_a)])
    # Passing a sieve means d < size; a class at exactly a sieve size counts as retained.
    at_sieves = np.array([cum[np.searchsorted(diam, s, side="left")] for s in table.sizes_m])
    target = np.array([curve.mass_below(s) for s in table.sizes_m])
    dev_sieves = np.abs(at_sieves - target) * 100.0 * scale
    target_at_classes = np.array([curve.mass_below(d) for d in diam])
    sup = np.maximum(np.abs(target_at_classes - cum[:-1]), np.abs(target_at_classes - cum[1:])).max()
    return Discretisation(diam, mass_a, number_a, rule, table.sizes_m.copy(), dev_sieves,
                          float(sup * 100.0 * scale))


def smallest_k(table: SieveTable, tolerance_pp: float, rule: str = "uniform-diameter") -> Discretisation:
    """The discretisation with the fewest classes whose sup deviation is at most ``tolerance_pp``."""
    if not tolerance_pp > 0:
        raise GsdInputError(f"--tolerance must be a positive number of percentage points, got {tolerance_pp:g}")
    for k in range(1, MAX_CLASSES + 1):
        disc = discretise(table, k, rule)
        if disc.sup_deviation_pp <= tolerance_pp:
            return disc
    raise GsdInputError(
        f"{table.source}: no discretisation with at most {MAX_CLASSES} classes meets --tolerance {tolerance_pp:g} "
        f"percentage points (best: {disc.sup_deviation_pp:.3g}); loosen the tolerance")

"""The continuous target distribution of a sieve table under a conversion rule.

Inside each sieve interval the diameters follow the rule's shape (uniform, or number
density proportional to d^-3 for ``uniform-mass``); the interval holds the table's mass
fraction. The number weights of ``paper`` are not used here: this is the curve the
table *means*, which samples and discretisations are measured against.
"""
from __future__ import annotations

import numpy as np

from gsd.convert import mean_cubed_diameter, within_shape
from gsd.table import SieveTable


def _mass_cdf(d, lo, hi, shape):
    d = np.clip(d, lo, hi)
    if shape == "uniform":
        return (d ** 4 - lo ** 4) / (hi ** 4 - lo ** 4)
    return (d - lo) / (hi - lo)


def _number_cdf(d, lo, hi, shape):
    d = np.clip(d, lo, hi)
    if shape == "uniform":
        return (d - lo) / (hi - lo)
    return (lo ** -2.0 - d ** -2.0) / (lo ** -2.0 - hi ** -2.0)


def mass_quantile(q, lo, hi, shape):
    if shape == "uniform":
        return (lo ** 4 + q * (hi ** 4 - lo ** 4)) ** 0.25
    return lo + q * (hi - lo)


class TargetCurve:
    """The continuous target: retained mass spread inside each interval per the rule."""

    def __init__(self, table: SieveTable, rule: str):
        self.lo, self.hi = table.sizes_m[:-1], table.sizes_m[1:]
        self.m = table.interval_mass_fractions
        self.shape = within_shape(rule)
        self.per_d3 = self.m / mean_cubed_diameter(self.lo, self.hi,
                                                   "uniform-mass" if self.shape == "inverse-cube" else "uniform-diameter")
        self.live = np.flatnonzero(self.m > 0)

    def mass_below(self, d: float) -> float:
        k = self.live
        return float(np.sum(self.m[k] * _mass_cdf(d, self.lo[k], self.hi[k], self.shape)))

    def number_between(self, a: float, b: float) -> float:
        k = self.live
        return float(np.sum(self.per_d3[k] * (_number_cdf(b, self.lo[k], self.hi[k], self.shape)
                                              - _number_cdf(a, self.lo[k], self.hi[k], self.shape))))

    def mass_passing(self, sizes: np.ndarray) -> np.ndarray:
        """Percent of the retained mass finer than each size (vectorised)."""
        sizes = np.asarray(sizes, float)
        return 100.0 * sum(self.m[k] * _mass_cdf(sizes, self.lo[k], self.hi[k], self.shape) for k in self.live)

    def number_passing(self, sizes: np.ndarray) -> np.ndarray:
        """Percent of the spheres finer than each size (vectorised)."""
        sizes = np.asarray(sizes, float)
        total = self.per_d3[self.live].sum()
        return 100.0 * sum(self.per_d3[k] * _number_cdf(sizes, self.lo[k], self.hi[k], self.shape)
                           for k in self.live) / total

    def mass_quantile(self, q: float) -> float:
        cum = 0.0
        for k in self.live:
            if q <= cum + self.m[k] or k == self.live[-1]:
                return float(mass_quantile(min(max((q - cum) / self.m[k], 0.0), 1.0), self.lo[k], self.hi[k], self.shape))
            cum += self.m[k]
        raise AssertionError("unreachable")

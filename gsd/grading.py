"""Grading metrics of a sieve curve or of a set of sphere diameters.

D_x is the size at which x percent of the mass passes, read the geotechnical way: linearly
in log(size) between the two sieves that bracket x (the semi-log grading chart). A
specimen graded against a table is read the same way, from its own mass passing at the
table's sieves, so target and specimen values differ only where their passing does. A
specimen without sieves (mono-sized, a mix) is read off its own mass-passing curve,
spheres sorted by diameter. Cu = D60 / D10 (uniformity) and
Cc = D30^2 / (D10 D60) (curvature) are dimensionless; sizes are metres.
"""
from __future__ import annotations

import numpy as np

from gsd.table import SieveTable

PERCENTILES = (10, 30, 50, 60)


def passing_curve(diameters_m: np.ndarray, sizes_m: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """Percent passing by mass and by number of a set of spheres, at each size (passing means d < size)."""
    d = np.sort(np.asarray(diameters_m, float))
    if d.size == 0:
        raise ValueError("no spheres to grade")
    mass = np.cumsum(d ** 3)
    idx = np.searchsorted(d, np.asarray(sizes_m, float), side="left")
    mass_passing = np.where(idx > 0, mass[np.maximum(idx - 1, 0)], 0.0) / mass[-1] * 100.0
    number_passing = idx / d.size * 100.0
    return mass_passing, number_passing


def _semilog_dx(s: np.ndarray, p: np.ndarray, x: float) -> float | None:
    """Size (m) at x percent passing from passing ``p`` (percent, ascending) at sieve sizes ``s`` (m)."""
    if x < p[0] or x > p[-1]:
        return None
    k = int(np.searchsorted(p, x, side="left"))
    if k == 0:
        return float(s[0])
    if p[k] == p[k - 1]:
        return float(s[k])
    t = (x - p[k - 1]) / (p[k] - p[k - 1])
    return float(np.exp(np.log(s[k - 1]) + t * (np.log(s[k]) - np.log(s[k - 1]))))


def _specimen_dx(d_sorted: np.ndarray, x: float) -> float:
    mass = np.cumsum(d_sorted ** 3)
    frac = mass / mass[-1] * 100.0
    return float(np.interp(x, frac, d_sorted))


def _summary(dx: dict, d_min: float, d_max: float) -> dict:
    d10, d30, d60 = dx["D10"], dx["D30"], dx["D60"]
    cu = d60 / d10 if d10 and d60 else None
    cc = d30 ** 2 / (d10 * d60) if d10 and d30 and d60 else None
    return {**{k: v for k, v in dx.items()}, "Cu": cu, "Cc": cc, "d_min_m": d_min, "d_max_m": d_max,
            "size_ratio": d_max / d_min}


def grading_metrics(source: SieveTable | np.ndarray, sizes_m: np.ndarray | None = None) -> dict:
    """D10, D30, D50, D60 (m), Cu, Cc, d_min, d_max (m), size ratio d_max/d_min, and passing per sieve.

    ``source`` is a table or an array of sphere diameters (a specimen); for a specimen the
    passing percentages are given at ``sizes_m`` (for instance the target table's sieves).
    A D_x below the finest sieve of a table with fines is None (it cannot be read).
    """
    if isinstance(source, SieveTable):
        dx = {f"D{x}": _semilog_dx(source.sizes_m, source.passing_mass, x) for x in PERCENTILES}
        out = _summary(dx, source.d_min, source.d_max)
        out["sieves"] = [{"size_m": float(s), "passing_mass": float(p)} for s, p in zip(source.sizes_m, source.passing_mass)]
        return out
    d = np.sort(np.asarray(source, float))
    if sizes_m is not None:
        pm, pn = passing_curve(d, sizes_m)
        dx = {f"D{x}": _semilog_dx(np.asarray(sizes_m, float), pm, x) for x in PERCENTILES}
    else:
        dx = {f"D{x}": _specimen_dx(d, x) for x in PERCENTILES}
    out = _summary(dx, float(d[0]), float(d[-1]))
    out["n_spheres"] = int(d.size)
    if sizes_m is not None:
        out["sieves"] = [{"size_m": float(s), "passing_mass": float(a), "passing_number": float(b)}
                         for s, a, b in zip(sizes_m, pm, pn)]
    return out

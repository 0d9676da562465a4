"""Mass-percent passing to number-percent passing and back, under a named rule.

Every rule says how diameters are spread inside one sieve interval [lo, hi]; the number
of spheres in interval k is then proportional to m_k / E_k[d^3], with m_k its mass
fraction and E_k[d^3] the mean cubed diameter of a sphere in that interval (equal
density for all spheres).

``paper``
    The conversion behind the paper's Table 2: every sphere retained between two sieves
    is counted at the opening of the sieve that retains it (the lower edge), E_k[d^3] = lo^3.
    It reproduces Table 2's number column (82.25, 98.07, 99.86) to within 0.11 points.
    Sampling with this rule follows Eq. 11 (diameter uniform inside the interval), so the
    sample is coarser by mass than the table: the rule is kept to reproduce the paper.
``uniform-diameter``
    Diameter uniform inside each interval, exactly the distribution Eq. 11 samples:
    E_k[d^3] = (hi^4 - lo^4) / (4 (hi - lo)). The expected mass fraction of every interval
    equals the table's.
``uniform-mass``
    Mass uniform in diameter inside each interval (number density proportional to d^-3),
    as some DEM codes fill a sieve interval: E_k[d^3] = (hi - lo) / Z with
    Z = (lo^-2 - hi^-2) / 2. Also exact in mass per interval, but with more fine spheres
    inside each interval than ``uniform-diameter``.
"""
from __future__ import annotations

import numpy as np

from gsd.errors import GsdInputError
from gsd.table import SieveTable

RULES = ("paper", "uniform-diameter", "uniform-mass")


def check_rule(rule: str) -> str:
    if rule not in RULES:
        raise GsdInputError(f"unknown conversion rule '{rule}' (use one of: {', '.join(RULES)})")
    return rule


def mean_cubed_diameter(lo: np.ndarray, hi: np.ndarray, rule: str) -> np.ndarray:
    """E[d^3] of one sphere inside each interval [lo, hi] under ``rule`` (m^3)."""
    lo, hi = np.asarray(lo, float), np.asarray(hi, float)
    check_rule(rule)
    if rule == "paper":
        return lo ** 3
    if rule == "uniform-diameter":
        return (hi ** 4 - lo ** 4) / (4.0 * (hi - lo))
    z = 0.5 * (lo ** -2.0 - hi ** -2.0)
    return (hi - lo) / z


def within_shape(rule: str) -> str:
    """How diameters are spread inside an interval when *sampling* under ``rule``."""
    return "inverse-cube" if check_rule(rule) == "uniform-mass" else "uniform"


def number_fractions(table: SieveTable, rule: str) -> np.ndarray:
    """Number fraction (0-1) of spheres in each interval of ``table`` under ``rule``."""
    lo, hi = table.sizes_m[:-1], table.sizes_m[1:]
    m = table.interval_mass_fractions
    w = np.divide(m, mean_cubed_diameter(lo, hi, rule))
    return w / w.sum()


def mass_fractions(sizes_m: np.ndarray, number_frac: np.ndarray, rule: str) -> np.ndarray:
    """Inverse of :func:`number_fractions`: mass fraction per interval from number fractions."""
    sizes_m = np.asarray(sizes_m, float)
    w = np.asarray(number_frac, float) * mean_cubed_diameter(sizes_m[:-1], sizes_m[1:], rule)
    return w / w.sum()


def convert(table: SieveTable, rule: str = "uniform-diameter") -> dict:
    """Table-2-style conversion: per sieve, size, percent passing by mass and by number.

    Number passing counts the retained material only (fines below the finest sieve have
    no size to count them by); mass passing is the table's own column.
    """
    n = number_fractions(table, rule)
    number_passing = 100.0 * np.concatenate([[0.0], np.cumsum(n)])
    number_passing[-1] = 100.0
    sieves = [
        {"sieve": label, "size_m": float(s), "passing_mass": float(pm), "passing_number": float(pn)}
        for label, s, pm, pn in zip(table.labels, table.sizes_m, table.passing_mass, number_passing)
    ]
    return {"rule": rule, "source": table.source, "fines_percent": table.fines_percent,
            "warnings": list(table.warnings), "sieves": sieves}

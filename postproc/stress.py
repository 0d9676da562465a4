"""Stress in a granular specimen from its contacts, and what consolidation reads off a level (pure maths).

Love-Weber: sigma_ij = (1 / V) sum over the contacts c in V of f_i^c l_j^c, with f^c the force on the
first sphere of a contact and l^c = x_1 - x_2 its branch vector, so that compression is positive (as
soil mechanics counts it). Units: Pa, m, N.
"""
from __future__ import annotations

import math

import numpy as np

G = 9.81  # m/s^2, as the decks' gravity

TENSOR_KEYS = ("xx", "yy", "zz", "xy", "xz", "yz")
_INDEX = {"xx": (0, 0), "yy": (1, 1), "zz": (2, 2), "xy": (0, 1), "xz": (0, 2), "yz": (1, 2)}


def love_weber(forces, branches, midpoints, box) -> dict:
    """The Love-Weber stress tensor (Pa) of the contacts whose midpoint lies in ``box``.

    ``forces``: (n, 3) force on the first sphere of each contact (normal plus tangential, N);
    ``branches``: (n, 3) x_1 - x_2 (m); ``midpoints``: (n, 3) (m); ``box``: ((x0, x1), (y0, y1), (z0, z1)).
    Returns the six components (symmetrised: the off-diagonal pairs averaged) and the contacts counted."""
    f = np.asarray(forces, float).reshape(-1, 3)
    l = np.asarray(branches, float).reshape(-1, 3)
    mid = np.asarray(midpoints, float).reshape(-1, 3)
    inside = np.ones(len(f), bool)
    for axis, (lo, hi) in enumerate(box):
        inside &= (mid[:, axis] >= lo) & (mid[:, axis] <= hi)
    volume = float(np.prod([hi - lo for lo, hi in box]))
    s = np.einsum("ci,cj->ij", f[inside], l[inside]) / volume
    s = 0.5 * (s + s.T)
    out = {k: float(s[i, j]) for k, (i, j) in _INDEX.items()}
    out["contacts"] = int(np.sum(inside))
    return out


def weight_above(z, radius, density, height, area) -> float:
    """The weight of the spheres whose centre lies above ``height``, per unit footprint (Pa): what gravity adds to
    the vertical stress at that height over what the lid presses."""
    z, r = np.asarray(z, float), np.asarray(radius, float)
    above = z > height
    return float(np.sum(density * 4.0 / 3.0 * math.pi * r[above] ** 3) * G / area)


def lid_stress_over(x, y, z, radius, youngs: float, lid: float, footprint) -> float:
    """The lid's elastic stress over part of the footprint ((x0, x1), (y0, y1)), Pa: the force kn (z + r - lid) of
    each sphere it presses, kn = E r as the deck's lid has it, of the spheres whose centre lies over that part."""
    x, y, z, r = (np.asarray(a, float) for a in (x, y, z, radius))
    (x0, x1), (y0, y1) = footprint
    over = (x >= x0) & (x <= x1) & (y >= y0) & (y <= y1)
    force = youngs * r * np.maximum(z + r - lid, 0.0)
    return float(np.sum(force[over]) / ((x1 - x0) * (y1 - y0)))


def k0(stress: dict) -> float | None:
    """(sigma_xx + sigma_yy) / (2 sigma_zz): the coefficient of earth pressure at rest when no side strains."""
    if not stress or stress.get("zz", 0.0) <= 0.0:
        return None
    return 0.5 * (stress["xx"] + stress["yy"]) / stress["zz"]


def mean_stress(stress: dict) -> float:
    return (stress["xx"] + stress["yy"] + stress["zz"]) / 3.0


def overlaps_over_radius(dist, r1, r2) -> dict:
    """Each contact's overlap r1 + r2 - |x1 - x2| over the smaller radius: its mean and largest (dimensionless)."""
    dist, r1, r2 = (np.asarray(a, float) for a in (dist, r1, r2))
    over = np.maximum(r1 + r2 - dist, 0.0) / np.minimum(r1, r2)
    if not len(over):
        return {"mean": None, "max": None}
    return {"mean": float(np.mean(over)), "max": float(np.max(over))}


def compression_indices(stresses, void_ratios) -> list:
    """C_c between successive levels: -(e_2 - e_1) / log10(sigma_2 / sigma_1) (dimensionless); None where a
    level has no void ratio or the two stresses are equal. On an unloading step it is the swelling index C_s."""
    out = []
    for (s1, e1), (s2, e2) in zip(zip(stresses, void_ratios), zip(stresses[1:], void_ratios[1:])):
        if e1 is None or e2 is None or s1 is None or s2 is None or s1 <= 0 or s2 <= 0 or s1 == s2:
            out.append(None)
        else:
            out.append(-(e2 - e1) / math.log10(s2 / s1))
    return out


def inertial_number(strain_rate: float, d_mean: float, density: float, stress: float) -> float | None:
    """I = strain rate x d_mean x sqrt(density / stress) (dimensionless)."""
    if stress is None or stress <= 0:
        return None
    return strain_rate * d_mean * math.sqrt(density / stress)

"""Local bond order: is a packing random or partly crystalline? (Steinhardt q6, held to freud's.)

The test is the usual solid-liquid one (ten Wolde, Ruiz-Montero and Frenkel), computed with
the Steinhardt q6m vectors (computed here in closed form; freud-analysis' ``Steinhardt`` is the
reference a test holds them to):

* neighbours: spheres i, j are neighbours when their centre distance is below
  ``NEIGHBOUR_FACTOR`` (r_i + r_j), i.e. within 1.2 d for mono-sized spheres;
* a bond i-j is *solid-like* when the normalised product of the two spheres' complex q6
  vectors, Re(q6(i) . q6(j)*) / (|q6(i)| |q6(j)|), exceeds ``Q_THRESHOLD`` (0.7);
* a sphere is *solid-like* when it has at least ``SOLID_BONDS`` (7) solid-like bonds.

An FCC or HCP crystal reads 100 % solid-like, a random close packing of spheres a few
percent at most (about 1 % for the paper's own code on its base scene). Mean q6 is the
Steinhardt order parameter averaged over spheres with at least one neighbour (0.575 for a
perfect FCC crystal, about 0.35-0.45 for random packings; dimensionless).
"""
from __future__ import annotations

import math

import numpy as np

from postproc.pairs import pairs_within

NEIGHBOUR_FACTOR = 1.2
Q_THRESHOLD = 0.7
SOLID_BONDS = 7
L = 6
CORE_WARNING_FRACTION = 0.05  # a core more solid-like than this is reported as partly crystalline

DEFINITIONS = {
    "solid_fraction": "fraction of all spheres that are solid-like (at least 7 bonds with normalised q6 product "
                      "> 0.7; neighbours within 1.2 (r_i + r_j)), dimensionless",
    "solid_fraction_core": "the same fraction over the spheres whose centres lie in the core box, dimensionless",
    "q6_mean": "Steinhardt q6 averaged over spheres with a neighbour (FCC 0.575), dimensionless",
    "q6_mean_core": "the same mean over core-box spheres, dimensionless",
}


BOND_CHUNK = 250_000  # pairs per block of the bond products, to bound memory at 10^6 spheres


def bond_order(pos: np.ndarray, r: np.ndarray, lengths=None, pairs=None) -> dict:
    """Per-sphere solid-like flags and q6 (arrays), for spheres at ``pos`` (n x 3, m) of radii ``r`` (m).

    ``lengths`` = (Lx, Ly) makes x and y periodic with those periods (a periodic-sided box);
    ``pairs`` = (i, j, vector j - i) of pairs_within at NEIGHBOUR_FACTOR, when the caller has them.
    Returns {"solid": bool array, "q6": float array (nan without neighbours), "bonds": int array}.

    Each sphere's q6m vector is the mean of Y_6m over its bonds (q6m_vectors, closed-form harmonics
    in numpy: 3x faster than freud's Steinhardt at 10^6 spheres, and the same numbers, which a test
    checks against freud's Steinhardt and SolidLiquid); the bond test is their normalised product.
    """
    pos = np.asarray(pos, float)
    r = np.asarray(r, float)
    n = len(r)
    if n == 0:
        return {"solid": np.zeros(0, bool), "q6": np.zeros(0), "bonds": np.zeros(0, int)}
    i, j, vec = pairs if pairs is not None else pairs_within(pos, r, NEIGHBOUR_FACTOR, lengths)
    qlm, count = q6m_vectors(i, j, vec, n)
    has = count > 0
    # q_l = sqrt(4 pi / (2l + 1) sum_m |q_lm|^2), m = -l..l: the m > 0 terms twice (|q_l,-m| = |q_lm|)
    weight = np.array([1.0] + [2.0] * L)
    q6 = np.sqrt(4.0 * np.pi / (2 * L + 1) * (np.abs(qlm) ** 2 @ weight))
    q6[~has] = np.nan
    bonds = solid_bonds(qlm, i, j, n)
    return {"solid": bonds >= SOLID_BONDS, "q6": q6, "bonds": bonds}


# d^m/dz^m of the Legendre polynomial P_6(z), m = 0..6, as polynomial coefficients (highest power first)
_P6_DERIVATIVES = [np.polyder(np.array([231.0, 0, -315, 0, 105, 0, -5]) / 16.0, m) for m in range(L + 1)]
_Y6_NORM = [math.sqrt((2 * L + 1) / (4 * math.pi) * math.factorial(L - m) / math.factorial(L + m)) for m in range(L + 1)]


def q6m_vectors(i: np.ndarray, j: np.ndarray, vec: np.ndarray, n: int) -> tuple[np.ndarray, np.ndarray]:
    """Each sphere's q6m, m = 0..6 (n x 7 complex; q_6,-m = (-1)^m conj(q_6m) is implied), the mean over its
    bonds of Y_6m(bond direction), and its bond count. Y_6m = N_m P_6^m(cos t) e^{i m phi}, with
    P_6^m(cos t) e^{i m phi} = d^m P_6/dz^m (z) ((x + i y)/|v|)^m; Y_6m(-v) = Y_6m(v), so both spheres
    of a bond take the same value (the Condon-Shortley sign is common to every sphere and cancels)."""
    count = np.bincount(i, minlength=n) + np.bincount(j, minlength=n)
    qlm = np.zeros((n, L + 1), complex)
    if len(i) == 0:
        return qlm, count
    u = np.asarray(vec, float)
    u = u / np.linalg.norm(u, axis=1)[:, None]
    z = u[:, 2]
    w = u[:, 0] + 1j * u[:, 1]
    power = np.ones(len(z), complex)
    both = np.concatenate([i, j])
    inv = 1.0 / np.where(count > 0, count, 1)
    for m in range(L + 1):
        y = _Y6_NORM[m] * np.polyval(_P6_DERIVATIVES[m], z) * power
        qlm[:, m] = (np.bincount(both, np.tile(y.real, 2), minlength=n)
                     + 1j * np.bincount(both, np.tile(y.imag, 2), minlength=n)) * inv
        power = power * w
    return qlm, count


def solid_bonds(qlm: np.ndarray, i: np.ndarray, j: np.ndarray, n: int) -> np.ndarray:
    """Solid-like bonds per sphere: pairs (i, j) with Re(q(i) . q(j)*) / (|q(i)| |q(j)|) > Q_THRESHOLD, the
    sums over m = -6..6 (``qlm`` holds m = 0..6; the m > 0 terms count twice)."""
    qlm = np.asarray(qlm)
    weight = np.sqrt(np.array([1.0] + [2.0] * (qlm.shape[1] - 1)))
    # Re(a . b*) of complex vectors is the real dot product of their (Re, Im) parts
    unit = np.concatenate([qlm.real * weight, qlm.imag * weight], axis=1).astype(np.float32)
    norm = np.sqrt(np.einsum("ij,ij->i", unit, unit, dtype=np.float64))
    unit /= np.where(norm > 0, norm, np.inf)[:, None].astype(np.float32)
    bonds = np.zeros(n, int)
    for s in range(0, len(i), BOND_CHUNK):
        a, b = i[s:s + BOND_CHUNK], j[s:s + BOND_CHUNK]
        solid = np.einsum("ij,ij->i", unit[a], unit[b]) > Q_THRESHOLD
        bonds += np.bincount(a[solid], minlength=n) + np.bincount(b[solid], minlength=n)
    return bonds


def order_metrics(pos: np.ndarray, r: np.ndarray, core_box=None, lengths=None, no_core_reason: str | None = None,
                  pairs=None) -> dict:
    """The ``order`` section of metrics.json (see DEFINITIONS); core values are None without a core box,
    and ``no_core_reason`` (the caller's reason there is none) goes into ``core_note``. ``pairs``: as bond_order."""
    b = bond_order(pos, r, lengths, pairs)
    out = {
        "solid_fraction": float(np.mean(b["solid"])) if len(r) else None,
        "q6_mean": float(np.nanmean(b["q6"])) if np.any(np.isfinite(b["q6"])) else None,
        "neighbour_factor": NEIGHBOUR_FACTOR, "q_threshold": Q_THRESHOLD, "solid_bonds": SOLID_BONDS,
    }
    if core_box is None:
        out.update({"solid_fraction_core": None, "q6_mean_core": None, "n_core": 0,
                    "core_note": f"no core box: {no_core_reason}" if no_core_reason else
                    "no core box (bed too thin), so no sphere is clear of walls, floor and surface"})
        return out
    (x0, x1), (y0, y1), (z0, z1) = core_box
    inside = ((pos[:, 0] >= x0) & (pos[:, 0] <= x1) & (pos[:, 1] >= y0) & (pos[:, 1] <= y1)
              & (pos[:, 2] >= z0) & (pos[:, 2] <= z1))
    n_core = int(inside.sum())
    out["n_core"] = n_core
    if n_core == 0:
        out.update({"solid_fraction_core": None, "q6_mean_core": None, "core_note": "no sphere centre in the core box"})
        return out
    q = b["q6"][inside]
    out["solid_fraction_core"] = float(np.mean(b["solid"][inside]))
    out["q6_mean_core"] = float(np.nanmean(q)) if np.any(np.isfinite(q)) else None
    if out["solid_fraction_core"] > CORE_WARNING_FRACTION:
        out["warning"] = (f"{100 * out['solid_fraction_core']:.1f} % of the core spheres are solid-like (over "
                          f"{100 * CORE_WARNING_FRACTION:.0f} %): the packing is partly crystalline, not random")
    return out

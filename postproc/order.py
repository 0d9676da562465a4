"""Local bond order: is a packing random or partly crystalline? (Steinhardt q6 through freud.)

The test is the usual solid-liquid one (ten Wolde, Ruiz-Montero and Frenkel), computed with
freud-analysis' ``Steinhardt`` q6m vectors:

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


def bond_order(pos: np.ndarray, r: np.ndarray, lengths=None) -> dict:
    """Per-sphere solid-like flags and q6 (arrays), for spheres at ``pos`` (n x 3, m) of radii ``r`` (m).

    ``lengths`` = (Lx, Ly) makes x and y periodic with those periods (a periodic-sided box).
    Returns {"solid": bool array, "q6": float array (nan without neighbours), "bonds": int array}.

    freud computes each sphere's q6m vector (``Steinhardt.particle_harmonics``) and q6 on our
    neighbour list; the bond test is the normalised product of those vectors, done here over the
    unique pairs. freud's ``SolidLiquid`` gives the same counts (a test compares them) but also
    clusters the solid-like spheres, which we do not use and which took most of its time.
    """
    import freud

    pos = np.asarray(pos, float)
    r = np.asarray(r, float)
    n = len(r)
    if n == 0:
        return {"solid": np.zeros(0, bool), "q6": np.zeros(0), "bonds": np.zeros(0, int)}
    i, j, vec = pairs_within(pos, r, NEIGHBOUR_FACTOR, lengths)
    i, j, vec = i.astype(np.int32), j.astype(np.int32), vec.astype(np.float32)  # freud's own types: half the memory
    # freud wants each bond both ways, sorted by the query sphere
    order = np.argsort(np.concatenate([i, j]), kind="stable")
    nlist = freud.locality.NeighborList.from_arrays(n, n, np.concatenate([i, j])[order], np.concatenate([j, i])[order],
                                                    np.concatenate([vec, -vec])[order])
    has = np.bincount(np.concatenate([i, j]), minlength=n) > 0
    del order, vec
    extent = np.ptp(pos, axis=0) + 4.0 * NEIGHBOUR_FACTOR * 2.0 * r.max() + 1.0
    if lengths is not None:
        extent[:2] = lengths
    box = freud.box.Box(Lx=float(extent[0]), Ly=float(extent[1]), Lz=float(extent[2]))
    box.periodic = (lengths is not None, lengths is not None, False)
    centred = pos - 0.5 * (pos.min(axis=0) + pos.max(axis=0))
    if lengths is not None:
        centred = box.wrap(centred)
    st = freud.order.Steinhardt(l=L)
    st.compute((box, centred.astype(np.float32)), neighbors=nlist)
    del nlist
    q6 = np.asarray(st.particle_order, float).copy()
    q6[~has] = np.nan
    bonds = solid_bonds(np.asarray(st.particle_harmonics), i, j, n)
    return {"solid": bonds >= SOLID_BONDS, "q6": q6, "bonds": bonds}


def solid_bonds(qlm: np.ndarray, i: np.ndarray, j: np.ndarray, n: int) -> np.ndarray:
    """Solid-like bonds per sphere: pairs (i, j) with Re(q(i) . q(j)*) / (|q(i)| |q(j)|) > Q_THRESHOLD."""
    qlm = np.asarray(qlm)
    unit = np.concatenate([qlm.real, qlm.imag], axis=1).astype(np.float32)  # freud's q6m are single precision
    # Re(a . b*) of complex vectors is the real dot product of their (Re, Im) parts
    norm = np.sqrt(np.einsum("ij,ij->i", unit, unit, dtype=np.float64))
    unit /= np.where(norm > 0, norm, np.inf)[:, None].astype(np.float32)
    bonds = np.zeros(n, int)
    for s in range(0, len(i), BOND_CHUNK):
        a, b = i[s:s + BOND_CHUNK], j[s:s + BOND_CHUNK]
        solid = np.einsum("ij,ij->i", unit[a], unit[b]) > Q_THRESHOLD
        bonds += np.bincount(a[solid], minlength=n) + np.bincount(b[solid], minlength=n)
    return bonds


def order_metrics(pos: np.ndarray, r: np.ndarray, core_box=None, lengths=None, no_core_reason: str | None = None) -> dict:
    """The ``order`` section of metrics.json (see DEFINITIONS); core values are None without a core box,
    and ``no_core_reason`` (the caller's reason there is none) goes into ``core_note``."""
    b = bond_order(pos, r, lengths)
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

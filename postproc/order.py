"""Local bond order: is a packing random or partly crystalline? (Steinhardt q6 through freud.)

The test is the usual solid-liquid one (ten Wolde, Ruiz-Montero and Frenkel), computed with
freud-analysis' ``SolidLiquid`` and ``Steinhardt``:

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
from scipy.spatial import cKDTree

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


def _neighbour_pairs(pos: np.ndarray, r: np.ndarray, lengths) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """(i, j, vector j - i) for every ordered neighbour pair, sorted by i; x, y periodic when ``lengths`` given."""
    p = pos - pos.min(axis=0)
    reach = NEIGHBOUR_FACTOR * (r + r.max())
    if lengths is not None:
        # z is made effectively open by a period far longer than any neighbour distance.
        lz = float(np.ptp(p[:, 2])) + 4.0 * float(reach.max()) + 1.0
        box = np.array([lengths[0], lengths[1], lz])
        p = np.mod(p, box)
        tree = cKDTree(p, boxsize=box)
    else:
        box = None
        tree = cKDTree(p)
    lists = tree.query_ball_point(p, reach, return_sorted=False)
    counts = np.fromiter((len(x) for x in lists), dtype=np.int64, count=len(lists))
    i = np.repeat(np.arange(len(p)), counts)
    j = np.fromiter((k for x in lists for k in x), dtype=np.int64, count=int(counts.sum()))
    vec = p[j] - p[i]
    if box is not None:
        vec -= np.round(vec / box) * box
    dist = np.linalg.norm(vec, axis=1)
    keep = (i != j) & (dist < NEIGHBOUR_FACTOR * (r[i] + r[j])) & (dist > 0)
    i, j, vec = i[keep], j[keep], vec[keep]
    order = np.lexsort((j, i))
    return i[order], j[order], vec[order]


def bond_order(pos: np.ndarray, r: np.ndarray, lengths=None) -> dict:
    """Per-sphere solid-like flags and q6 (arrays), for spheres at ``pos`` (n x 3, m) of radii ``r`` (m).

    ``lengths`` = (Lx, Ly) makes x and y periodic with those periods (a periodic-sided box).
    Returns {"solid": bool array, "q6": float array (nan without neighbours), "bonds": int array}.
    """
    import freud

    pos = np.asarray(pos, float)
    r = np.asarray(r, float)
    n = len(r)
    if n == 0:
        return {"solid": np.zeros(0, bool), "q6": np.zeros(0), "bonds": np.zeros(0, int)}
    i, j, vec = _neighbour_pairs(pos, r, lengths)
    extent = np.ptp(pos, axis=0) + 4.0 * NEIGHBOUR_FACTOR * 2.0 * r.max() + 1.0
    if lengths is not None:
        extent[:2] = lengths
    box = freud.box.Box(Lx=float(extent[0]), Ly=float(extent[1]), Lz=float(extent[2]))
    box.periodic = (lengths is not None, lengths is not None, False)
    centred = pos - 0.5 * (pos.min(axis=0) + pos.max(axis=0))
    if lengths is not None:
        centred = box.wrap(centred)
    nlist = freud.locality.NeighborList.from_arrays(n, n, i, j, vec)
    system = (box, centred.astype(np.float32))
    sl = freud.order.SolidLiquid(l=L, q_threshold=Q_THRESHOLD, solid_threshold=SOLID_BONDS, normalize_q=True)
    sl.compute(system, neighbors=nlist)
    st = freud.order.Steinhardt(l=L)
    st.compute(system, neighbors=nlist)
    q6 = np.asarray(st.particle_order, float).copy()
    has = np.bincount(i, minlength=n) > 0
    q6[~has] = np.nan
    bonds = np.asarray(sl.num_connections, int)
    return {"solid": bonds >= SOLID_BONDS, "q6": q6, "bonds": bonds}


def order_metrics(pos: np.ndarray, r: np.ndarray, core_box=None, lengths=None) -> dict:
    """The ``order`` section of metrics.json (see DEFINITIONS); core values are None without a core box."""
    b = bond_order(pos, r, lengths)
    out = {
        "solid_fraction": float(np.mean(b["solid"])) if len(r) else None,
        "q6_mean": float(np.nanmean(b["q6"])) if np.any(np.isfinite(b["q6"])) else None,
        "neighbour_factor": NEIGHBOUR_FACTOR, "q_threshold": Q_THRESHOLD, "solid_bonds": SOLID_BONDS,
    }
    if core_box is None:
        out.update({"solid_fraction_core": None, "q6_mean_core": None, "n_core": 0,
                    "core_note": "no core box (bed too thin), so no sphere is clear of walls, floor and surface"})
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

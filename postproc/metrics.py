"""Specimen metrics (pure functions; SI units; positions and radii in metres).

Every function documents the definition it computes; docs/metrics.md, "Metrics" repeats them.
A specimen sits on the floor z = z0 of a box with footprint [x0, x1] x [y0, y1].
"""
from __future__ import annotations

import math

import numpy as np
from scipy.spatial import cKDTree

from postproc.geometry import slab_volume, sphere_box_volume, sphere_volume
from postproc.pairs import pairs_within, radius_classes

SURFACES = ("columns", "tops", "centres", "max")
# Eq. 15 as the paper's numbers read (its h_ave is not defined there): the mean over columns about this
# many mean diameters wide of each column's highest sphere top. On specimens made by the paper's own
# code (YADE, base protocol, N 5000, 10 x 3 columns of 3.3 d on the 1.0 x 0.3 m box) this gives
# 0.423 and 0.419 against the printed 0.425.
EQ15_COLUMN_D = 3.3


def surface_height(x, y, z, r, footprint, z0=0.0, surface="tops", cell=None) -> float:
    """h_ave of Eq. 15: the mean height of the bed's upper surface above the floor z0, metres.

    ``columns`` (the paper's reading, porosity_paper): the footprint cut into
    round(L / cell) columns along each side, ``cell`` EQ15_COLUMN_D mean diameters by
    default; each column's height is the highest sphere top, z_i + r_i, of the spheres whose
    centres it holds (the floor if none), and h_ave their mean. ``tops``: the footprint
    sampled on a fine grid of square columns of side ``cell`` (default: the mean radius);
    above each column centre the surface is the highest point of any sphere covering it,
    z_i + sqrt(r_i^2 - rho^2) with rho the horizontal distance, and ``centres`` the highest
    centre of a sphere covering it; a column no sphere covers counts as the floor.
    ``max`` takes the single highest sphere top. The bed is rough, so the choice matters:
    on the base scene ``columns`` reads 0.04 looser than ``tops``.
    """
    if surface not in SURFACES:
        raise ValueError(f"surface must be one of {SURFACES}, got {surface!r}")
    x, y, z, r = (np.asarray(a, float) for a in (x, y, z, r))
    if surface == "max":
        return float(np.max(z + r) - z0)
    (x0, x1), (y0, y1) = footprint
    if surface == "columns":
        cell = float(cell if cell is not None else EQ15_COLUMN_D * 2.0 * r.mean())
        nx, ny = (max(1, int(round((hi - lo) / cell))) for lo, hi in footprint)
        ix = np.clip(((x - x0) / (x1 - x0) * nx).astype(int), 0, nx - 1)
        iy = np.clip(((y - y0) / (y1 - y0) * ny).astype(int), 0, ny - 1)
        height = np.full(nx * ny, float(z0))
        np.maximum.at(height, ix * ny + iy, z + r)
        return float(np.mean(height) - z0)
    cell = float(cell if cell is not None else r.mean())
    nx = max(1, int(round((x1 - x0) / cell)))
    ny = max(1, int(round((y1 - y0) / cell)))
    cx = x0 + (np.arange(nx) + 0.5) * (x1 - x0) / nx
    cy = y0 + (np.arange(ny) + 0.5) * (y1 - y0) / ny
    gx, gy = np.meshgrid(cx, cy, indexing="ij")
    cols = np.column_stack([gx.ravel(), gy.ravel()])
    # Only the upper layers can be the surface. Covering the columns with the spheres that reach
    # within a few d_max of the top is exact when every column ends up above that cut, since no
    # sphere left out reaches it; otherwise (a bare patch of floor) all spheres are used.
    reach = z + r if surface == "tops" else z
    cut = float(reach.max()) - SURFACE_LAYER_DMAX * 2.0 * float(r.max())
    upper = reach >= cut
    height = _column_heights(cols, x[upper], y[upper], z[upper], r[upper], z0, surface)
    low = height < cut
    if np.any(low):  # those columns again, with every sphere that can cover one of them
        gap = cKDTree(cols[low]).query(np.column_stack([x, y]), distance_upper_bound=float(r.max()))[0]
        near = np.isfinite(gap)
        if np.any(near):
            height[low] = _column_heights(cols[low], x[near], y[near], z[near], r[near], z0, surface)
    return float(np.mean(height) - z0)


SURFACE_LAYER_DMAX = 4.0  # depth below the highest sphere searched first for the surface


def _column_heights(cols, x, y, z, r, z0, surface) -> np.ndarray:
    """Highest cover of each column centre (``tops``: sphere surface, ``centres``: centre), z0 if none."""
    height = np.full(len(cols), float(z0))
    col_tree = cKDTree(cols)
    for g in radius_classes(r):  # each class searched at its own largest radius, so fines gather few columns
        m = cKDTree(np.column_stack([x[g], y[g]])).sparse_distance_matrix(col_tree, float(r[g].max()),
                                                                           output_type="ndarray")
        sph, col, rho = g[m["i"]], m["j"], m["v"]
        covered = rho <= r[sph]
        sph, col, rho = sph[covered], col[covered], rho[covered]
        top = z[sph] + np.sqrt(np.maximum(r[sph] ** 2 - rho ** 2, 0.0)) if surface == "tops" else z[sph]
        np.maximum.at(height, col, top)
    return height


def porosity_paper(x, y, z, r, footprint, z0=0.0, surface="columns") -> tuple[float, float]:
    """Eq. 15: porosity 1 - V_s / (h_ave A), with A the footprint area; returns (porosity, h_ave)."""
    (x0, x1), (y0, y1) = footprint
    h = surface_height(x, y, z, r, footprint, z0, surface)
    area = (x1 - x0) * (y1 - y0)
    vs = float(np.sum(sphere_volume(r)))
    return 1.0 - vs / (h * area), h


EQ15_MIN_DEPTH_DMAX = 3.0  # Eq. 15 is reported only for beds at least this many largest diameters deep


def eq15_not_applicable(porosity: float, h_ave: float, d_max: float) -> str | None:
    """Why an Eq. 15 porosity must not be shown as a value, or None when it may.

    Eq. 15 divides the solid volume by the footprint times a surface height; the surface's
    roughness (up to a radius of the largest spheres) and the loose layer at the floor are a
    share of the bed of order d_max / h. Under EQ15_MIN_DEPTH_DMAX largest diameters that share
    is a third or more, and the surface definitions disagree by more than any packing effect.
    A value outside [0, 1) is impossible for any packing.
    """
    if not (0.0 <= porosity < 1.0) or not math.isfinite(porosity):
        return f"impossible value {porosity:.3g} (outside 0..1): the surface definition does not fit this bed"
    if h_ave < EQ15_MIN_DEPTH_DMAX * d_max:
        return (f"bed {h_ave / d_max:.2g} largest diameters deep, under {EQ15_MIN_DEPTH_DMAX:g}: the surface and "
                f"floor layers are most of it, so Eq. 15 measures them rather than the packing")
    return None


def rattlers_by_class(zw, radii, types=None) -> dict:
    """Rattlers (fewer than 2 contacts, walls included) per size class, and their share of the solid mass.

    Classes are the atom types when given, else the distinct radii (up to 64 of them; a
    continuous distribution gets no per-class table). ``rattler_mass_fraction``: rattlers'
    volume over the total solid volume. In a graded soil loose fines in the pores of the coarse
    skeleton are physical; they carry no load and little mass.
    """
    zw, radii = np.asarray(zw, float), np.asarray(radii, float)
    vol = sphere_volume(radii)
    rattler = zw < 2
    out: dict = {"rattler_mass_fraction": float(vol[rattler].sum() / vol.sum()) if len(vol) else 0.0}
    if types is not None:
        keys = np.asarray(types).astype(int)
    else:
        keys = np.unique(np.round(radii, 12), return_inverse=True)[1]
        if keys.max(initial=0) >= 64:
            out["rattlers_by_class"] = None
            return out
    rows = []
    for k in np.unique(keys):
        sel = keys == k
        rows.append({"class": int(k) if types is not None else int(k) + 1, "radius_m": float(radii[sel].mean()),
                     "n": int(sel.sum()), "rattler_fraction": float(rattler[sel].mean()),
                     "mass_fraction": float(vol[sel].sum() / vol.sum())})
    out["rattlers_by_class"] = rows
    return out


def core_box(footprint, z0, h_ave, margin):
    """The measurement box: the footprint and the bed shrunk by ``margin`` from walls, floor and surface."""
    (x0, x1), (y0, y1) = footprint
    box = ((x0 + margin, x1 - margin), (y0 + margin, y1 - margin), (z0 + margin, z0 + h_ave - margin))
    if any(b[1] <= b[0] for b in box):
        return None
    return box


def periodic_images(x, y, z, r, footprint):
    """The spheres and, for a footprint periodic in x and y, the images of those that cross its sides.

    A dump holds wrapped centres: a sphere poking out through x1 fills the cell at x0 too. A box that
    reaches a periodic side must count that part, or it reads the cell's edges as pore space (0.015
    too loose on the demo's 4.1 d_max cell, 0.084 on a simple cubic lattice cut through its spheres).
    """
    x, y, z, r = (np.asarray(a, float) for a in (x, y, z, r))
    (x0, x1), (y0, y1) = footprint
    lx, ly = x1 - x0, y1 - y0
    parts = [(x, y, z, r)]
    for sx in (-1, 0, 1):
        for sy in (-1, 0, 1):
            if sx == sy == 0:
                continue
            near = np.ones(len(r), bool)
            if sx:
                near &= (x - r < x0) if sx > 0 else (x + r > x1)
            if sy:
                near &= (y - r < y0) if sy > 0 else (y + r > y1)
            parts.append((x[near] + sx * lx, y[near] + sy * ly, z[near], r[near]))
    return tuple(np.concatenate(a) for a in zip(*parts))


def porosity_in_box(x, y, z, r, box) -> float:
    """Porosity inside a box, from exact sphere-box intersection volumes (not centre counting).
    In a periodic cell pass the spheres with their images (periodic_images)."""
    solid = float(np.sum(sphere_box_volume(x, y, z, r, box)))
    vol = float(np.prod([b[1] - b[0] for b in box]))
    return 1.0 - solid / vol


# The core box's uncertainty. Blocks a grain or two wide are not independent samples of a packing: a
# grain cut by the face between two blocks puts its volume in one or the other, and a dense patch
# leaves a loose one beside it, so neighbouring blocks are anti-correlated and the spread of their mean,
# s / sqrt(m), shrinks as the blocks grow (measured: 8 seeds each of a mono, a walled graded and a
# periodic graded bed, docs/interval.md). The box's own standard error is that spread at m = 1 block:
# it is read off the power law through the spread at every block grid from BLOCK_MIN_SIDE (a fraction
# of max(BLOCK_MIN_DMAX d_max, BLOCK_MIN_DMEAN d_mean)) to at least BLOCKS_MIN blocks.
BLOCK_MIN_DMAX = 1.0
BLOCK_MIN_DMEAN = 3.0
BLOCK_MIN_SIDE = 0.5      # the smallest block, as a fraction of max(d_max, 3 d_mean)
BLOCKS_PER_AXIS = 16      # the finest grid along any axis
BLOCKS_MIN = 4            # the coarsest grid in the fit
BLOCK_GRIDS_MIN = 3       # distinct grids a fit needs
BLOCK_GROWTH = 1.25       # from one grid's side to the next
BLOCK_SPHERES_MAX = 20000  # a larger box's law is measured on a central sub-box of its shape holding about this many
COVERAGE_Z = 1.96         # the half-width: this many standard errors (95 %, normal)


def block_grids(box, side_min: float) -> list[tuple[int, int, int]]:
    """Grids (blocks per axis) with every block side at least ``side_min``, from the finest (at most
    BLOCKS_PER_AXIS per axis) to the coarsest with BLOCKS_MIN blocks, each grid once."""
    lengths = [hi - lo for lo, hi in box]
    grids, s = [], side_min
    while s <= max(lengths):
        n = tuple(int(min(BLOCKS_PER_AXIS, max(1, math.floor(L / s)))) for L in lengths)
        if int(np.prod(n)) >= BLOCKS_MIN and n not in grids:
            grids.append(n)
        s *= BLOCK_GROWTH
    return grids


def block_porosities(x, y, z, r, box, n: tuple[int, int, int]) -> np.ndarray:
    """Porosity of each block of the box cut n[0] x n[1] x n[2] (to 2e-4 of a sphere's volume per
    sphere, sphere_box_volume with 24 points). Each sphere reaching into the box
    gives its exact volume to every block it overlaps (one pass per offset from its lowest block)."""
    lo = np.array([b[0] for b in box], float)
    size = (np.array([b[1] for b in box], float) - lo) / np.asarray(n)
    c = np.column_stack([x, y, z]).astype(float)
    r = np.asarray(r, float)
    near = np.all((c + r[:, None] > lo) & (c - r[:, None] < lo + size * np.asarray(n)), axis=1)
    c, r = c[near], r[near]
    first = np.clip(np.floor((c - r[:, None] - lo) / size), 0, np.asarray(n) - 1).astype(int)
    last = np.clip(np.floor((c + r[:, None] - lo) / size), 0, np.asarray(n) - 1).astype(int)
    solid = np.zeros(int(np.prod(n)))
    span = (last - first).max(axis=0) + 1 if len(r) else np.zeros(3, int)
    for off in np.ndindex(*span):
        idx = first + np.asarray(off)
        sel = np.all(idx <= last, axis=1)
        if not np.any(sel):
            continue
        i = idx[sel]
        b0 = lo + i * size
        b1 = b0 + size
        # 24 quadrature points: 2e-4 of a sphere's volume is far below any block's spread
        v = sphere_box_volume(c[sel, 0], c[sel, 1], c[sel, 2], r[sel],
                              ((b0[:, 0], b1[:, 0]), (b0[:, 1], b1[:, 1]), (b0[:, 2], b1[:, 2])), points=24)
        solid += np.bincount(np.ravel_multi_index(i.T, n), weights=v, minlength=solid.size)
    return (1.0 - solid / float(np.prod(size))).reshape(n)


def porosity_uncertainty(x, y, z, r, box, d_mean: float, d_max: float) -> dict:
    """Standard error and 95 % half-width of a box's porosity, read from how block means spread.

    For every block grid of block_grids (sides from BLOCK_MIN_SIDE max(d_max, 3 d_mean) up), the
    variance s_m^2 of the porosities of its m blocks is computed exactly; a least-squares line through
    log(s_m^2) against the log of the block volume, read at the box's own volume, gives the variance of
    one block the size of the box: the box's standard error squared (at the box itself this is the
    spread of the mean of m blocks, s_m / sqrt(m), followed to m = 1). A box holding more than
    BLOCK_SPHERES_MAX spheres has its law measured on a central sub-box of its shape holding about that
    many. The half-width is COVERAGE_Z of the standard error. A box
    thinner than d_max on any side gets none: the scaling cannot be read across it
    (measured: on a periodic Table 2 slab 0.7 d_max thick the spread of 8 seeds is a quarter of what
    its blocks claim). The
    ``exponent``, the slope of log(s_m / sqrt(m)) against log(m), says how fast the spread of the mean
    falls with block size: 0 for independent
    blocks (the batch-means estimate), positive where neighbours are anti-correlated. Under
    BLOCK_GRIDS_MIN grids (a box thinner than the smallest block, or too small for BLOCKS_MIN) it gives
    no value and says why. It says nothing of a bias the whole box shares (a wall, the surface, the
    protocol). Returns {"half_width", "standard_error", "exponent", "blocks", "grids", "block_m", "note"}.
    """
    side = BLOCK_MIN_SIDE * max(BLOCK_MIN_DMAX * d_max, BLOCK_MIN_DMEAN * d_mean)
    lengths = [float(hi - lo) for lo, hi in box]
    thin = min(lengths) < BLOCK_MIN_DMAX * d_max  # blocks thinner than the coarse grains: no scaling to read
    sub = _sub_box(x, y, z, box, side)
    grids = [] if thin else block_grids(sub, side)
    if len(grids) < BLOCK_GRIDS_MIN:
        return {"half_width": None, "standard_error": None, "exponent": None, "blocks": None, "grids": len(grids),
                "block_m": None,
                "note": (f"the core box ({' x '.join(f'{L:.3g}' for L in lengths)} m) is thinner than the largest "
                         f"grain ({d_max:.3g} m) on a side: every block is, and their spread cannot be scaled to the "
                         "box, so one run gives no interval (replicate seeds do; a deeper bed gives a thicker core)"
                         if thin else
                         f"the core box ({' x '.join(f'{L:.3g}' for L in lengths)} m) holds {len(grids)} grid(s) of "
                         f"{BLOCKS_MIN} or more blocks at least {side:.3g} m wide, under the {BLOCK_GRIDS_MIN} its "
                         "spread's scaling needs: too small for an interval from one run")}
    sub_volume = float(np.prod([hi - lo for lo, hi in sub]))
    m = np.array([float(np.prod(n)) for n in grids])
    var = np.array([block_porosities(x, y, z, r, sub, n).var(ddof=1) for n in grids])
    first = [(hi - lo) / k for (lo, hi), k in zip(sub, grids[0])]
    if np.any(var <= 0):  # a lattice whose blocks tile it: every block the same
        return {"half_width": 0.0, "standard_error": 0.0, "exponent": None, "blocks": int(m.max()), "grids": len(grids),
                "block_m": first, "note": None}
    # the block variance against the block volume, read at the box's volume
    return _read_at_box(sub_volume / m, var, float(np.prod(lengths)), int(m.max()), len(grids), first)


def _read_at_box(sizes, variances, box_size: float, pieces: int, cuts: int, first) -> dict:
    """The interval from the variances of pieces of the box at several sizes (block volumes, slab
    thicknesses): a least-squares line through log(variance) against log(size), read at the box's size,
    is the box's standard error squared; ``exponent`` is the slope of the spread of the mean against the
    number of pieces (0 for independent pieces)."""
    beta, icpt = np.polyfit(np.log(sizes), np.log(variances), 1)
    box_se = float(math.exp(0.5 * (icpt + beta * math.log(box_size))))
    return {"half_width": COVERAGE_Z * box_se, "standard_error": box_se, "exponent": float(-(beta + 1) / 2),
            "blocks": pieces, "grids": cuts, "block_m": first, "note": None}


# In a periodic cell the core box spans the whole period in x and y, and blocks narrower than the period
# overstate its error: the cell holds its spheres, so what one column of the period lacks its neighbours
# hold, and the box's porosity fluctuates only with how the solid is shared out in height (measured: 8
# seeds of the demo's cell spread 0.0025 where its blocks claimed 0.0041 on average; docs/interval.md).
# Its error is read from slabs of the whole period instead: the core cut into k slabs, k = 2 to SLABS_MAX.
SLABS_MAX = 8
SLAB_BINS = 840           # profile bins across the core: every k of 2-8 cuts it into whole bins


def slab_porosity_uncertainty(z, r, box, d_max: float) -> dict:
    """Standard error and 95 % half-width of the porosity of a core box that spans a periodic cell's
    whole period in x and y, from the spread of the porosities of its horizontal slabs.

    Pass the wrapped spheres without images (the box is the whole period: every sphere's whole volume is
    in it at its height). For k = 2 to SLABS_MAX the core is cut into k slabs of the whole period and the
    variance of their porosities computed exactly (from porosity_profile); a least-squares line through
    log(variance) against log(slab thickness), read at the core's thickness, gives the box's standard
    error squared, as porosity_uncertainty does with blocks. A core thinner than d_max gets none (the
    slabs would be layers of the coarse grains). Returns porosity_uncertainty's keys, ``blocks`` the
    finest cut's slabs and ``grids`` the number of cuts.
    """
    (x0, x1), (y0, y1), (z1, z2) = box
    thickness = z2 - z1
    if thickness < BLOCK_MIN_DMAX * d_max:
        return {"half_width": None, "standard_error": None, "exponent": None, "blocks": None, "grids": 0,
                "block_m": None,
                "note": (f"the core box is {thickness:.3g} m deep, less than the largest grain ({d_max:.3g} m): its "
                         "slabs are layers of the coarse grains, and their spread cannot be scaled to the box, so one "
                         "run gives no interval (replicate seeds do; a deeper bed gives a thicker core)")}
    _, profile = porosity_profile(np.asarray(z, float), np.asarray(r, float), ((x0, x1), (y0, y1)), z1, z2,
                                  thickness / SLAB_BINS)
    cuts = np.arange(2, SLABS_MAX + 1)
    var = np.array([profile[:SLAB_BINS].reshape(k, -1).mean(axis=1).var(ddof=1) for k in cuts])
    first = [x1 - x0, y1 - y0, thickness / SLABS_MAX]
    if np.any(var <= 0):  # a lattice whose layers the cuts follow
        return {"half_width": 0.0, "standard_error": 0.0, "exponent": None, "blocks": SLABS_MAX, "grids": len(cuts),
                "block_m": first, "note": None}
    return _read_at_box(thickness / cuts, var, thickness, SLABS_MAX, len(cuts), first)


def _sub_box(x, y, z, box, side: float):
    """The box, or where it holds more than BLOCK_SPHERES_MAX sphere centres a central box of its shape
    holding about that many (no side under two blocks of ``side``)."""
    c = np.column_stack([x, y, z])
    inside = int(np.sum(np.all((c >= [b[0] for b in box]) & (c < [b[1] for b in box]), axis=1)))
    if inside <= BLOCK_SPHERES_MAX:
        return tuple(tuple(b) for b in box)
    f = (BLOCK_SPHERES_MAX / inside) ** (1 / 3)
    out = []
    for lo, hi in box:
        half = max(f * (hi - lo), min(hi - lo, 2 * side)) / 2
        mid = (lo + hi) / 2
        out.append((mid - half, mid + half))
    return tuple(out)


def porosity_profile(z, r, footprint, z0, top, dz):
    """Porosity in horizontal slices of thickness dz over the whole footprint; returns (slice centres, porosity).

    Each sphere's exact volume in every slice it crosses (spherical segments) is summed.
    """
    (x0, x1), (y0, y1) = footprint
    z, r = np.asarray(z, float), np.asarray(r, float)
    area = (x1 - x0) * (y1 - y0)
    dz = max(dz, (top - z0) / PROFILE_MAX_SLICES)  # a sphere far above the bed must not make 10^8 slices
    n_slices = max(1, int(math.ceil((top - z0) / dz)))
    solid = np.zeros(n_slices)
    first = np.floor((z - r - z0) / dz).astype(int)
    span = int(np.max(np.ceil(2 * r / dz))) + 1
    for k in range(span + 1):
        idx = first + k
        ok = (idx >= 0) & (idx < n_slices)
        lo = z0 + idx[ok] * dz
        np.add.at(solid, idx[ok], slab_volume(z[ok], r[ok], lo, lo + dz))
    centres = z0 + (np.arange(n_slices) + 0.5) * dz
    return centres, 1.0 - solid / (area * dz)


CONTACT_TOLERANCE = 1e-4  # default relative gap still counted as a contact in geometric contacts


def wall_contacts(x, y, z, r, footprint, z0=0.0, periodic=False, tolerance=0.0):
    """Per sphere: overlap with each box plane touched (floor, and side walls unless periodic).

    Returns (count, overlap_sum): number of planes each sphere touches (overlap >= -tolerance r:
    a sphere resting exactly on the floor, or a gap from rounding the coordinates, still counts
    when tolerance > 0) and the sum of the positive overlaps (m).
    """
    x, y, z, r = (np.asarray(a, float) for a in (x, y, z, r))
    (x0, x1), (y0, y1) = footprint
    overlaps = [r - (z - z0)]
    if not periodic:
        overlaps += [r - (x - x0), r - (x1 - x), r - (y - y0), r - (y1 - y)]
    raw = np.stack(overlaps)
    touching = raw > 0 if tolerance <= 0 else raw >= -tolerance * r
    return touching.sum(axis=0), np.maximum(raw, 0.0).sum(axis=0)


def geometric_contacts(pos, r, tolerance=0.0, periodic_lengths=None):
    """Sphere pairs whose centre distance is at most (r_i + r_j)(1 + tolerance) (the paper's "1 d" rule).

    A tolerance of zero misses touching spheres whose coordinates were rounded (a touching FCC
    written with 6 digits loses most of its contacts); CONTACT_TOLERANCE (1e-4) absorbs rounding
    to 6 significant digits and adds no pair of a random packing that is truly 0.01 % apart.

    ``periodic_lengths`` (Lx, Ly) wraps x and y for periodic sides. Returns an (M, 2) index array.
    """
    return contacts_among(pairs_within(pos, r, 1.0 + tolerance, periodic_lengths), r, tolerance)


def contacts_among(pairs, r, tolerance=0.0):
    """geometric_contacts from a wider search already made: the (i, j, vector) pairs of pairs_within at a
    factor of at least 1 + tolerance, kept where |vector| <= (r_i + r_j)(1 + tolerance)."""
    i, j, vec = pairs
    r = np.asarray(r, float)
    keep = np.einsum("ij,ij->i", vec, vec) <= ((r[i] + r[j]) * (1.0 + tolerance)) ** 2
    return np.column_stack([i[keep], j[keep]])


def coordination(n_atoms, pairs, wall_count=None) -> dict:
    """Mean coordination number and its distribution from contact pairs (index array (M, 2)).

    ``coordination_mean``: 2 M / N, sphere-sphere contacts only; ``with_walls``: wall contacts
    added; ``no_rattlers``: mean over spheres with at least 2 contacts (walls included), the
    rattlers (fewer than 2) left out; ``rattler_fraction``: their share of N;
    ``distribution``: fraction of spheres with Z = 0, 1, 2, ... (walls included).
    """
    z = np.bincount(np.asarray(pairs, int).ravel(), minlength=n_atoms).astype(float)
    zw = z + (wall_count if wall_count is not None else 0)
    rattler = zw < 2
    hist = np.bincount(zw.astype(int))
    return {
        "coordination_mean": float(z.mean()) if n_atoms else 0.0,
        "coordination_with_walls": float(zw.mean()) if n_atoms else 0.0,
        "coordination_no_rattlers": float(zw[~rattler].mean()) if np.any(~rattler) else 0.0,
        "rattler_fraction": float(rattler.mean()) if n_atoms else 0.0,
        "coordination_distribution": (hist / max(n_atoms, 1)).tolist(),
        "n_contacts": int(len(pairs)),
    }, zw


def fabric_tensor(normals) -> dict:
    """Eq. 14: F_ij = (1/N_c) sum n_i n_j over contact normals (unit vectors, sign irrelevant).

    Also its eigenvalues (ascending), ``anisotropy_vertical`` = F_zz - (F_xx + F_yy)/2
    (positive when contacts line up with gravity) and ``anisotropy_horizontal`` = |F_xx - F_yy|
    (the in-plane difference of the paper's Figures 9-10). Isotropic: F = I/3, both zero.
    """
    n = np.asarray(normals, float)
    if len(n) == 0:
        return {"tensor": None, "eigenvalues": None, "anisotropy_vertical": None, "anisotropy_horizontal": None,
                "n_contacts": 0}
    n = n / np.linalg.norm(n, axis=1, keepdims=True)
    f = n.T @ n / len(n)
    return {"tensor": f.tolist(), "eigenvalues": np.linalg.eigvalsh(f).tolist(),
            "anisotropy_vertical": float(f[2, 2] - 0.5 * (f[0, 0] + f[1, 1])),
            "anisotropy_horizontal": float(abs(f[0, 0] - f[1, 1])), "n_contacts": int(len(n))}


def shell_fraction(pos, radii_r, footprint, z0, top, periodic=False):
    """Fraction of a sphere shell of radius r around each point that lies inside the specimen.

    Each boundary plane at distance h < r removes a cap of (1 - h/r)/2 of the shell; caps of
    different planes are summed, which is exact while they do not overlap (away from edges).
    Returns an array (points, radii).
    """
    (x0, x1), (y0, y1) = footprint
    dists = [pos[:, 2] - z0, top - pos[:, 2]]
    if not periodic:
        dists += [pos[:, 0] - x0, x1 - pos[:, 0], pos[:, 1] - y0, y1 - pos[:, 1]]
    frac = np.ones((len(pos), len(radii_r)))
    for h in dists:
        frac -= 0.5 * (1.0 - np.minimum(np.maximum(h, 0.0)[:, None] / radii_r[None, :], 1.0))
    return np.clip(frac, 1e-9, 1.0)


RDF_MIN_BINS, RDF_MAX_BINS = 60, 1000
PROFILE_MAX_SLICES = 10_000


def rdf(pos, r, footprint, z0, top, dr=0.001, r_max=None, max_refs=20000, rng=0, periodic=False) -> dict:
    """Radial distribution function g(r), Eq. 13, normalised so that g -> 1 at large r.

    g(r) = N(r) / (4 pi r^2 dr rho f(r)), averaged over reference spheres, where N(r) counts
    centres in [r, r + dr), rho = N / (A h) is the number density of the bed of height
    ``top - z0`` and f(r) is the fraction of the shell inside the bed (walls, floor and free
    surface corrected by :func:`shell_fraction`). Up to ``max_refs`` references, a seeded
    random subset when there are more. Also returns r in units of the mean diameter and the
    peaks: the first (contact) peak and the two components of the split second peak,
    searched near sqrt(3) d and 2 d. The bin is ``dr`` (m) unless that gives fewer than 60 or
    more than 1000 bins out to ``r_max``; the bin used is returned as ``dr_m``.
    """
    pos = np.asarray(pos, float)
    r = np.asarray(r, float)
    d_mean = 2.0 * r.mean()
    (x0, x1), (y0, y1) = footprint
    volume = (x1 - x0) * (y1 - y0) * (top - z0)
    rho = len(pos) / volume
    r_max = r_max if r_max is not None else 3.0 * d_mean
    # The paper's bin (0.001 m) as long as it gives RDF_MIN_BINS to RDF_MAX_BINS bins out to r_max:
    # the bin follows the spheres' own scale, so a specimen in mm read as m stays 1000 bins.
    dr = min(max(dr, r_max / RDF_MAX_BINS), r_max / RDF_MIN_BINS)
    edges = np.arange(0.0, r_max + dr, dr)
    centres = 0.5 * (edges[:-1] + edges[1:])
    gen = np.random.default_rng(rng)
    refs = np.arange(len(pos)) if len(pos) <= max_refs else np.sort(gen.choice(len(pos), max_refs, replace=False))
    boxsize = None
    p = pos
    if periodic:
        lx, ly = x1 - x0, y1 - y0
        # z is not periodic: the box spans every centre (spheres in flight far above the bed too) with r_max below
        # and 3 r_max above to spare, so that no pair is found through its wrap
        zlo = min(z0, float(pos[:, 2].min()))
        p = np.column_stack([np.mod(pos[:, 0] - x0, lx), np.mod(pos[:, 1] - y0, ly), pos[:, 2] - zlo + r_max])
        boxsize = np.array([lx, ly, max(top, float(pos[:, 2].max())) - zlo + 4 * r_max])
    tree = cKDTree(p, boxsize=boxsize)
    # every (reference, neighbour) distance up to r_max in one compiled query; zero is the reference itself
    dist = cKDTree(p[refs], boxsize=boxsize).sparse_distance_matrix(tree, r_max, output_type="ndarray")["v"]
    counts = np.histogram(dist[dist > 0], bins=edges)[0].astype(float)
    # the mean shell fraction, a block of references at a time (references x bins would be 160 MB)
    frac = sum(shell_fraction(pos[refs[k:k + 2000]], centres, footprint, z0, top, periodic).sum(axis=0)
               for k in range(0, len(refs), 2000)) / len(refs)
    shell = 4.0 * np.pi * centres ** 2 * dr * rho * frac * len(refs)
    g = counts / shell
    return {"r_m": centres.tolist(), "r_over_d": (centres / d_mean).tolist(), "g": g.tolist(), "dr_m": dr,
            "d_mean_m": d_mean, "n_refs": int(len(refs)), "peaks": rdf_peaks(centres / d_mean, g)}


def rdf_peaks(x, g) -> dict:
    """First peak (largest g in 0.8-1.3 d) and split second peak (largest g in 1.55-1.85 d and in 1.85-2.15 d)."""
    x, g = np.asarray(x), np.asarray(g)

    def peak(lo, hi):
        m = (x >= lo) & (x < hi)
        if not np.any(m):
            return None
        k = np.flatnonzero(m)[np.argmax(g[m])]
        return {"r_over_d": float(x[k]), "g": float(g[k])}

    return {"first": peak(0.8, 1.3), "second_sqrt3": peak(1.55, 1.85), "second_2": peak(1.85, 2.15)}


def stability_ratio(f_atoms, pair_normal_force, wall_normal_force, n_pair_contacts, n_wall_contacts,
                    definition="mean") -> float:
    """S_c (Eq. 10) from per-sphere resultant forces and per-contact normal forces (N).

    ``mean`` (default; YADE's unbalanced force): mean |F_i| over spheres divided by the mean
    normal contact force over all contacts (pairs and walls). ``sum`` (Eq. 10 as printed):
    sum |F_i| over sum |f_n|. F_i includes gravity, so a sphere at rest on its contacts has F_i = 0.
    """
    fres = np.linalg.norm(np.asarray(f_atoms, float), axis=1)
    fn = float(np.sum(pair_normal_force) + np.sum(wall_normal_force))
    nc = n_pair_contacts + n_wall_contacts
    if fn == 0 or nc == 0 or len(fres) == 0:
        return math.inf
    if definition == "mean":
        return float(fres.mean() / (fn / nc))
    return float(fres.sum() / fn)


POROSITY_KEYS = ("porosity_bulk", "porosity_core", "porosity_paper", "voronoi.porosity_cells")


def density_state(metrics: dict, e_min: float | None, e_max: float | None) -> dict:
    """Void ratio e = n / (1 - n) and solid fraction 1 - n beside every porosity n reported (null where n is),
    and the relative density D_r = (e_max - e) / (e_max - e_min) of the bulk (core box) when the scene
    gives the laboratory e_min and e_max (material.e_min, material.e_max)."""
    out = {}
    for key in POROSITY_KEYS:
        n = metrics
        for part in key.split("."):
            n = n.get(part) if isinstance(n, dict) else None
        ok = isinstance(n, float) and 0.0 <= n < 1.0
        out[key] = {"porosity": n if ok else None, "void_ratio": n / (1.0 - n) if ok else None,
                    "solid_fraction": 1.0 - n if ok else None}
    bulk = out["porosity_bulk"]["void_ratio"]
    if e_min is None or e_max is None:
        out["relative_density"] = None
        out["relative_density_note"] = "set material.e_min and material.e_max (laboratory limits) for D_r"
    elif bulk is None:
        out["relative_density"] = None
        out["relative_density_note"] = "no bulk porosity (no core box), so no D_r"
    else:
        out["relative_density"] = (e_max - bulk) / (e_max - e_min)
    return out



def porosity_as(quantity: str, porosity: float, e_min: float | None = None, e_max: float | None = None) -> float:
    """A porosity n as ``quantity``: itself, the void ratio e = n / (1 - n), or the relative density
    D_r = 100 (e_max - e) / (e_max - e_min), percent."""
    if quantity == "porosity":
        return porosity
    e = porosity / (1 - porosity)
    if quantity == "void_ratio":
        return e
    return 100 * (e_max - e) / (e_max - e_min)


def target_verdict(target: dict, porosity: float | None, uncertainty: float | None) -> dict:
    """A `[target]` request (quantity, value, porosity, tolerance, e_min, e_max) judged against the
    specimen's bulk porosity: met when |n - n_target| <= its 95 % half-width + the tolerance, on target
    when within the tolerance alone."""
    out = dict(target)
    out["achieved_porosity"], out["uncertainty"] = porosity, uncertainty
    out["achieved"] = None if porosity is None else porosity_as(target["quantity"], porosity, target.get("e_min"),
                                                                 target.get("e_max"))
    out["met"] = porosity is not None and abs(porosity - target["porosity"]) <= (uncertainty or 0.0) + target["tolerance"]
    # within the tolerance itself: what a further attempt aims at, where a wide interval alone lets a value pass
    out["on_target"] = porosity is not None and abs(porosity - target["porosity"]) <= target["tolerance"]
    out.pop("problem", None)
    # the reach the full scene has: the cells' range moved by the offset this run measured between the scene and
    # its cell at the chosen controls (a small cell packs differently from the full bed)
    cell, reach = target.get("cell_porosity"), target.get("reachable_porosity")
    out["reachable_porosity_scene"] = None if porosity is None or cell is None or not reach else \
        [float(x) + porosity - cell for x in reach]
    if not out["met"]:
        got = "no bulk porosity" if porosity is None else f"porosity {porosity:.4f}"
        out["problem"] = (f"target missed: {got}, not within {uncertainty or 0:.4f} (its 95 % half-width) + "
                          f"{target['tolerance']:g} of the target {target['porosity']:.4f} (specimen kept)")
    return out

"""Pictures of a specimen, drawn with matplotlib (Agg, no display): a vertical section and a plan view.

Both draw spheres at their true size in metres on equal axes, so what a picture shows can be
measured off it. Large specimens stay readable because neither draws every sphere: the
section draws only the spheres its plane cuts, the plan view only the top slab.
"""
from __future__ import annotations

from pathlib import Path

import matplotlib

matplotlib.use("Agg")
import matplotlib.pyplot as plt  # noqa: E402
import numpy as np  # noqa: E402
from matplotlib.collections import EllipseCollection  # noqa: E402
from matplotlib.colors import LogNorm, Normalize  # noqa: E402
from matplotlib.patches import Rectangle  # noqa: E402

from postproc.figure_files import save_png  # noqa: E402


def section_cut(y, r, plane_y: float) -> tuple[np.ndarray, np.ndarray]:
    """Spheres cut by the vertical plane y = plane_y: (their indices, radius of each cut circle, m).

    A sphere is cut when |y_i - plane_y| < r_i; the cut is a circle of radius
    sqrt(r_i^2 - (y_i - plane_y)^2) centred at (x_i, z_i). A sphere that only touches the
    plane (cut radius 0) is not drawn.
    """
    y, r = np.asarray(y, float), np.asarray(r, float)
    off = np.abs(y - plane_y)
    idx = np.flatnonzero(off < r)
    return idx, np.sqrt(r[idx] ** 2 - off[idx] ** 2)


def top_slab(z, r, floor_z: float, h_ave: float, depth: float) -> np.ndarray:
    """Indices of the spheres whose top lies above floor_z + h_ave - depth, lowest first (painter's order)."""
    z, r = np.asarray(z, float), np.asarray(r, float)
    idx = np.flatnonzero(z + r > floor_z + h_ave - depth)
    return idx[np.argsort(z[idx], kind="stable")]


def _size_norm(d_mm: np.ndarray):
    lo, hi = float(np.min(d_mm)), float(np.max(d_mm))
    if hi <= lo * 1.0001:  # one size: any colour will do, but the bar must not be degenerate
        return Normalize(lo * 0.95, hi * 1.05)
    return LogNorm(lo, hi) if hi / lo > 3 else Normalize(lo, hi)


def _circles(ax, cx, cy, radius, **kw) -> EllipseCollection:
    """Circles of true radius (data units) at (cx, cy), as one collection: no artist per sphere."""
    d = 2.0 * np.asarray(radius, float)
    coll = EllipseCollection(d, d, np.zeros_like(d), units="xy", offsets=np.column_stack([cx, cy]),
                             offset_transform=ax.transData, edgecolor="k", linewidth=0.2, **kw)
    ax.add_collection(coll)
    return coll


def draw_section(ax, x, y, z, r, plane_y: float, footprint, floor_z=0.0) -> EllipseCollection:
    """Draw the section on ``ax``; returns the circle collection (one circle per cut sphere)."""
    idx, rho = section_cut(y, r, plane_y)
    d_mm = 2e3 * np.asarray(r, float)
    norm = _size_norm(d_mm)  # over all spheres, so colours mean the same in every picture
    coll = _circles(ax, np.asarray(x)[idx], np.asarray(z)[idx], rho, cmap="viridis", norm=norm)
    coll.set_array(d_mm[idx])
    top = float(np.max(np.asarray(z)[idx] + rho)) if len(idx) else floor_z + 1e-3
    _outline(ax, footprint[0], (floor_z, top), ("x (m)", "z (m)"))
    return coll


def _outline(ax, horizontal, vertical, labels) -> None:
    """The container's outline, equal axes with a small margin, axis labels."""
    (a0, a1), (b0, b1) = horizontal, vertical
    ax.add_patch(Rectangle((a0, b0), a1 - a0, b1 - b0, fill=False, lw=0.8, ec="0.4"))
    ax.set_xlim(a0 - 0.01 * (a1 - a0), a1 + 0.01 * (a1 - a0))
    ax.set_ylim(b0 - 0.02 * (b1 - b0), b1 + 0.05 * (b1 - b0))
    ax.set_aspect("equal")
    ax.set_xlabel(labels[0])
    ax.set_ylabel(labels[1])


def _figure(width_m: float, height_m: float):
    """A figure 10 inches wide whose height follows the picture's aspect, within 2.5-8 inches."""
    return plt.subplots(figsize=(10.0, min(8.0, max(2.5, 10.0 * height_m / width_m + 1.2))))


def section_picture(out: str | Path, x, y, z, r, footprint, floor_z=0.0, plane_y=None) -> dict:
    """PNG of the vertical section y = plane_y (default: mid-depth); returns path, plane and cut count."""
    (_, _), (y0, y1) = footprint
    plane_y = 0.5 * (y0 + y1) if plane_y is None else float(plane_y)
    fig, ax = _figure(footprint[0][1] - footprint[0][0], float(np.max(np.asarray(z) + np.asarray(r)) - floor_z))
    coll = draw_section(ax, x, y, z, r, plane_y, footprint, floor_z)
    n_cut = len(coll.get_offsets())
    fig.colorbar(coll, ax=ax, label="sphere diameter (mm)", shrink=0.8)
    ax.set_title(f"vertical section at y = {plane_y:.4g} m: {n_cut} spheres cut, drawn at their cut radius")
    out = _save(fig, out)
    return {"path": str(out), "plane_y_m": plane_y, "n_cut": n_cut}


def plan_picture(out: str | Path, x, y, z, r, footprint, floor_z: float, h_ave: float, depth=None) -> dict:
    """PNG of the top slab seen from above, coloured by the height of each sphere's top."""
    x, y, z, r = (np.asarray(a, float) for a in (x, y, z, r))
    depth = 2.0 * float(np.max(r)) if depth is None else float(depth)
    idx = top_slab(z, r, floor_z, h_ave, depth)
    (x0, x1), (y0, y1) = footprint
    fig, ax = _figure(x1 - x0, y1 - y0)
    coll = _circles(ax, x[idx], y[idx], r[idx], cmap="cividis")
    coll.set_array(z[idx] + r[idx])
    _outline(ax, (x0, x1), (y0, y1), ("x (m)", "y (m)"))
    fig.colorbar(coll, ax=ax, label="height of sphere top (m)", shrink=0.8)
    ax.set_title(f"plan view of the top {depth:.3g} m ({len(idx)} spheres; lower ones drawn first)")
    out = _save(fig, out)
    return {"path": str(out), "n_drawn": int(len(idx)), "slab_depth_m": depth}


def _save(fig, path) -> Path:
    return save_png(fig, path, 120, left=0.07, right=0.99, bottom=0.1, top=0.92)

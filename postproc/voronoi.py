"""Local (per-sphere) porosity from a radical Voronoi tessellation, computed by LAMMPS in-process.

The radical (Laguerre) tessellation splits space between spheres of different sizes along
the planes of equal tangent length, so each sphere owns the cell that is "nearest" to it
with its radius counted. The local porosity of sphere i is 1 - V_sphere,i / V_cell,i.
LAMMPS' VORONOI package (compute voronoi/atom with ``radius``) does the geometry; the
spheres are handed over through the library interface, so no file is written.

Cells next to the walls, the floor and the free surface are cut by the box, so only the
spheres inside the core box (2 d_max clear of all of them) are reported.
"""
from __future__ import annotations

import threading

import numpy as np

from postproc.geometry import sphere_volume
from postproc.lammps_lib import import_lammps

# One LAMMPS instance at a time: studies analyse runs in threads, and the library's MPI set-up
# is not made for two instances at once in one process.
_LAMMPS_LOCK = threading.Lock()


def cell_volumes(pos: np.ndarray, r: np.ndarray, box, periodic_xy: bool = False) -> np.ndarray:
    """Radical Voronoi cell volume of every sphere (m^3), inside ``box`` = ((x0, x1), (y0, y1), (z0, z1))."""
    lammps = import_lammps()
    with _LAMMPS_LOCK:
        return _cell_volumes(lammps, pos, r, box, periodic_xy)


def _cell_volumes(lammps, pos, r, box, periodic_xy) -> np.ndarray:
    lmp = lammps.lammps(cmdargs=["-log", "none", "-screen", "none", "-nocite"])
    try:
        (x0, x1), (y0, y1), (z0, z1) = box
        lmp.commands_list([
            "units si", "atom_style sphere", "atom_modify map array",
            f"boundary {'p p' if periodic_xy else 'f f'} f",
            "region b block " + " ".join(f"{float(v):.17g}" for v in (x0, x1, y0, y1, z0, z1)) + " units box",
            "create_box 1 b",
        ])
        n = len(r)
        ids = list(range(1, n + 1))
        lmp.create_atoms(n, ids, [1] * n, np.ascontiguousarray(pos, dtype=float).ravel().tolist())
        if lmp.get_natoms() != n:
            raise ValueError(f"LAMMPS kept {lmp.get_natoms()} of {n} spheres: some centres lie outside {box}")
        lid = lmp.numpy.extract_atom("id")[:n]
        radius = lmp.numpy.extract_atom("radius")
        radius[:n] = np.asarray(r, float)[lid - 1]
        lmp.commands_list(["variable r atom radius", "compute cells all voronoi/atom radius v_r", "run 0"])
        vol = np.array(lmp.numpy.extract_compute("cells", lammps.LMP_STYLE_ATOM, lammps.LMP_TYPE_ARRAY)[:n, 0])
        out = np.empty(n)
        out[lid - 1] = vol
        return out
    finally:
        lmp.close()


def local_porosity(pos, r, box, core, periodic_xy: bool = False) -> dict:
    """Per-sphere porosity 1 - V_s/V_cell of the spheres whose centre is inside ``core`` (a box like ``box``).

    Returns the mean, standard deviation and 5/50/95 percentiles over those spheres, and
    ``porosity_cells`` = 1 - sum V_s / sum V_cell, the porosity of the union of their cells.
    """
    pos, r = np.asarray(pos, float), np.asarray(r, float)
    vol = cell_volumes(pos, r, box, periodic_xy)
    (cx0, cx1), (cy0, cy1), (cz0, cz1) = core
    inside = ((pos[:, 0] >= cx0) & (pos[:, 0] <= cx1) & (pos[:, 1] >= cy0) & (pos[:, 1] <= cy1)
              & (pos[:, 2] >= cz0) & (pos[:, 2] <= cz1))
    if not np.any(inside):
        return {"n_spheres": 0}
    vs = sphere_volume(r[inside])
    phi = 1.0 - vs / vol[inside]
    p5, p50, p95 = np.percentile(phi, [5, 50, 95])
    return {"n_spheres": int(inside.sum()), "porosity_mean": float(phi.mean()), "porosity_std": float(phi.std()),
            "porosity_p5": float(p5), "porosity_median": float(p50), "porosity_p95": float(p95),
            "porosity_cells": float(1.0 - vs.sum() / vol[inside].sum())}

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

import os
import shutil
import subprocess
import sys
import tempfile
import threading
from pathlib import Path

import numpy as np

from postproc.errors import PostprocError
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
        # Across a periodic side a cell is cut by the images of the spheres beyond it, which are LAMMPS'
        # ghosts: with no pair style there are none unless asked for, and every cell at a side then ran
        # on to the container's face (a 7700-sphere Table 2 cell's cells added up to 1.21x its box, and
        # read porosity 0.435 where its spheres fill 0.317). A cell reaches at most 2.2 d_max from its
        # centre (local_porosity): ghosts that far out cut every cell as the unbounded tessellation does.
        ghosts = [f"comm_modify cutoff {GHOST_DMAX * 2.0 * float(np.max(r)):.17g}"] if periodic_xy else []
        lmp.commands_list(ghosts + ["variable r atom radius", "compute cells all voronoi/atom radius v_r", "run 0"])
        lid = np.array(lmp.numpy.extract_atom("id")[:n])  # read again: the run may have reordered the atoms
        vol = np.array(lmp.numpy.extract_compute("cells", lammps.LMP_STYLE_ATOM, lammps.LMP_TYPE_ARRAY)[:n, 0])
        out = np.empty(n)
        out[lid - 1] = vol
        return out
    finally:
        lmp.close()


VORONOI_HALO_DMAX = 3.0  # spheres farther than this outside the core box cannot shape a core sphere's cell
GHOST_DMAX = 2.5  # periodic images kept this far beyond a periodic side (the 2.2 d_max bound, and a margin)


def local_porosity(pos, r, box, core, periodic_xy: bool = False) -> dict:
    """Per-sphere porosity 1 - V_s/V_cell of the spheres whose centre is inside ``core`` (a box like ``box``).

    Returns the mean, standard deviation and 5/50/95 percentiles over those spheres, and
    ``porosity_cells`` = 1 - sum V_s / sum V_cell, the porosity of the union of their cells.

    Only the spheres within ``VORONOI_HALO_DMAX`` largest diameters of the core box are
    tessellated. A point of a core sphere's cell lies within about one d_max of its centre in a
    packed bed (no pore is wider than the grains around it), and a sphere j can claim such a
    point only if its centre is within d_max + sqrt(d_max^2 + r_j^2) < 2.2 d_max: a halo of 3
    d_max leaves the core cells as the whole bed's tessellation makes them (a test checks it).
    """
    return start_local_porosity(pos, r, box, core, periodic_xy)()


def start_local_porosity(pos, r, box, core, periodic_xy: bool = False):
    """:func:`local_porosity`, begun: returns a function that gives its result.

    A bed of more than PARALLEL_MIN_SPHERES is tessellated by separate processes that run while
    the caller computes its other metrics; a smaller one is tessellated when the result is asked for.
    """
    pos, r = np.asarray(pos, float), np.asarray(r, float)
    inside = _in_box(pos, core)
    if not np.any(inside):
        return lambda: {"n_spheres": 0}
    halo = VORONOI_HALO_DMAX * 2.0 * float(r.max())
    near = _in_box(pos, [(lo - halo, hi + halo) for lo, hi in core], skip_xy=periodic_xy)
    pending = _start_core_volumes(pos[near], r[near], inside[near], box, periodic_xy, halo)
    vs = sphere_volume(r[inside])

    def result() -> dict:
        vol = pending()
        phi = 1.0 - vs / vol
        p5, p50, p95 = np.percentile(phi, [5, 50, 95])
        return {"n_spheres": int(inside.sum()), "porosity_mean": float(phi.mean()), "porosity_std": float(phi.std()),
                "porosity_p5": float(p5), "porosity_median": float(p50), "porosity_p95": float(p95),
                "porosity_cells": float(1.0 - vs.sum() / vol.sum())}
    return result


PARALLEL_MIN_SPHERES = 200_000  # below this, starting other processes costs more than it saves
MAX_WORKERS = 2


def _start_core_volumes(pos, r, own, box, periodic_xy, halo):
    """Cell volumes of the spheres flagged ``own`` (a function giving them); slabs on other processes when large.

    Each slab holds an equal share of the owned spheres and is tessellated with the spheres within
    ``halo`` above and below it, by the argument of :func:`local_porosity`; z is never periodic,
    so slabs need no wrapping. Each process runs its own LAMMPS instance.
    """
    workers = min(MAX_WORKERS, len(os.sched_getaffinity(0)))
    if workers < 2 or len(r) < PARALLEL_MIN_SPHERES:
        return lambda: cell_volumes(pos, r, box, periodic_xy)[own]
    z = pos[:, 2]
    cuts = np.quantile(z[own], np.linspace(0.0, 1.0, workers + 1))
    cuts[0], cuts[-1] = -np.inf, np.inf
    tmp = Path(tempfile.mkdtemp(prefix="sievepack-voronoi-"))
    slabs = []
    for k, (lo, hi) in enumerate(zip(cuts[:-1], cuts[1:])):
        take = (z >= lo - halo) & (z < hi + halo)
        mine = own & (z >= lo) & (z < hi)
        # The slab's own container, cut a halo beyond its spheres: in the whole bed's, the cells of the
        # halo's outer spheres would reach across the empty rest of it and cost twice the slab's others.
        (x0, x1), (y0, y1), (z0, z1) = box
        slab_box = ((x0, x1), (y0, y1), (max(z0, lo - halo), min(z1, hi + halo)))
        job = tmp / f"slab{k}.npz"
        np.savez(job, pos=pos[take], r=r[take], box=np.asarray(slab_box, float), periodic=periodic_xy)
        # a fresh interpreter, not multiprocessing: spawning would re-run a user's unguarded script
        proc = subprocess.Popen([sys.executable, "-m", "postproc.voronoi", str(job)], stdout=subprocess.PIPE,
                                stderr=subprocess.PIPE, text=True, cwd=Path(__file__).resolve().parents[1])
        slabs.append((proc, job, mine, mine[take]))

    def result() -> np.ndarray:
        out = np.empty(len(r))
        try:
            for proc, job, mine, mine_in_job in slabs:
                _, err = proc.communicate()
                if proc.returncode:
                    raise PostprocError(f"the Voronoi slab process failed: {err.strip().splitlines()[-1:]}")
                out[mine] = np.load(job.with_suffix(".npy"))[mine_in_job]
        finally:
            shutil.rmtree(tmp, ignore_errors=True)
        return out[own]
    return result


def _slab_main(job: str) -> None:
    """``python -m postproc.voronoi SLAB.npz``: the cell volumes of a slab, written to SLAB.npy."""
    d = np.load(job)
    box = tuple(tuple(float(v) for v in row) for row in d["box"])
    np.save(Path(job).with_suffix(".npy"), cell_volumes(d["pos"], d["r"], box, bool(d["periodic"])))


def _in_box(pos, box, skip_xy: bool = False) -> np.ndarray:
    """Centres inside ``box`` ((x0, x1), (y0, y1), (z0, z1)); x and y not tested when ``skip_xy`` (periodic)."""
    inside = np.ones(len(pos), bool)
    for axis, (lo, hi) in enumerate(box):
        if skip_xy and axis < 2:
            continue
        inside &= (pos[:, axis] >= lo) & (pos[:, axis] <= hi)
    return inside


if __name__ == "__main__":
    _slab_main(sys.argv[1])

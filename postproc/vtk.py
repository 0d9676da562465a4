"""ParaView-ready output: one legacy VTK file holding the spheres and their contact network.

Layout of the file (binary, big-endian, as the legacy format requires):

* POINTS: the N sphere centres (m).
The dataset is an UNSTRUCTURED_GRID (rather than POLYDATA) so that general readers such as
meshio read it too; ParaView treats both alike.

* cells 0..N-1: one vertex cell per sphere, so the spheres show even with no contacts.
* cells N..N+M-1: one line cell per sphere-sphere contact, from centre to centre. Contacts that wrap
  around a periodic side are left out (a line across the whole box would mislead); their
  number is in the file's title line.
* POINT_DATA: ``radius`` (m), ``type`` (LIGGGHTS atom type = size class), ``velocity`` (m/s),
  ``contacts`` (sphere-sphere contacts of the sphere, from the contact dump, or -1 when unknown).
* CELL_DATA: ``normal_force`` (N, magnitude of the contact's normal force; 0 on the sphere
  vertices), ``force`` (N, magnitude of the whole contact force), ``is_contact`` (0 sphere, 1 contact).

In ParaView: open the file, Glyph > Sphere, Scale Array ``radius``, Scale Factor 2 (the glyph
source has unit diameter); for the network, Threshold on ``is_contact`` (1 to 1)
then Tube, coloured or scaled by ``normal_force``.
"""
from __future__ import annotations

from pathlib import Path

import numpy as np

from postproc.dumps import Frame

VTK_VERTEX, VTK_LINE = 1, 3  # VTK cell type codes


def _block(fh, arr: np.ndarray, dtype: str) -> None:
    fh.write(np.ascontiguousarray(arr, dtype=dtype).tobytes())
    fh.write(b"\n")


def contact_cells(frame: Frame, contacts: Frame | None) -> tuple[np.ndarray, np.ndarray, np.ndarray, int]:
    """(point index pairs, |f_n|, |f|, number of periodic contacts left out) of the contact dump."""
    if contacts is None or len(contacts) == 0 or "id" not in frame.columns:
        return np.empty((0, 2), int), np.empty(0), np.empty(0), 0
    ids = frame["id"].astype(np.int64)
    index = np.full(int(ids.max()) + 1, -1, dtype=np.int64)
    index[ids] = np.arange(len(ids))
    pairs = np.column_stack([index[contacts["id1"].astype(np.int64)], index[contacts["id2"].astype(np.int64)]])
    keep = np.all(pairs >= 0, axis=1) & (contacts["periodic"] == 0)
    fn = np.linalg.norm(np.column_stack([contacts["fnx"], contacts["fny"], contacts["fnz"]]), axis=1)
    f = np.linalg.norm(np.column_stack([contacts["fx"], contacts["fy"], contacts["fz"]]), axis=1)
    periodic = int(np.sum(contacts["periodic"] != 0))
    return pairs[keep], fn[keep], f[keep], periodic


def write_specimen_vtk(path: str | Path, frame: Frame, contacts: Frame | None = None) -> Path:
    """Write the spheres of ``frame`` (x, y, z, radius; type, v, c_ncon when present) and the contacts."""
    path = Path(path)
    n = len(frame)
    pos = np.column_stack([frame["x"], frame["y"], frame["z"]])
    pairs, fn, f, periodic = contact_cells(frame, contacts)
    m = len(pairs)
    zeros = np.zeros(n)
    vel = np.column_stack([frame[c] if frame.has(c) else zeros for c in ("vx", "vy", "vz")])
    types = frame["type"] if frame.has("type") else np.ones(n)
    ncon = frame["c_ncon"] if frame.has("c_ncon") else -np.ones(n)
    path.parent.mkdir(parents=True, exist_ok=True)
    with open(path, "wb") as fh:
        title = f"sievepack specimen: {n} spheres, {m} contacts, {periodic} periodic contacts left out"
        fh.write(f"# vtk DataFile Version 3.0\n{title}\nBINARY\nDATASET UNSTRUCTURED_GRID\n".encode())
        fh.write(f"POINTS {n} double\n".encode())
        _block(fh, pos, ">f8")
        cells = np.concatenate([np.column_stack([np.ones(n), np.arange(n)]).ravel(),
                                np.column_stack([np.full(m, 2), pairs]).ravel()])
        fh.write(f"CELLS {n + m} {2 * n + 3 * m}\n".encode())
        _block(fh, cells, ">i4")
        fh.write(f"CELL_TYPES {n + m}\n".encode())
        _block(fh, np.concatenate([np.full(n, VTK_VERTEX), np.full(m, VTK_LINE)]), ">i4")
        fh.write(f"POINT_DATA {n}\n".encode())
        for name, arr, dtype in (("radius", frame["radius"], "double"), ("type", types, "int"),
                                 ("contacts", ncon, "int")):
            fh.write(f"SCALARS {name} {dtype} 1\nLOOKUP_TABLE default\n".encode())
            _block(fh, np.rint(arr) if dtype == "int" else arr, ">i4" if dtype == "int" else ">f8")
        fh.write(b"VECTORS velocity double\n")
        _block(fh, vel, ">f8")
        fh.write(f"CELL_DATA {n + m}\n".encode())
        for name, arr in (("normal_force", fn), ("force", f)):
            fh.write(f"SCALARS {name} double 1\nLOOKUP_TABLE default\n".encode())
            _block(fh, np.concatenate([np.zeros(n), arr]), ">f8")
        fh.write(b"SCALARS is_contact int 1\nLOOKUP_TABLE default\n")
        _block(fh, np.concatenate([np.zeros(n), np.ones(m)]), ">i4")
    return path

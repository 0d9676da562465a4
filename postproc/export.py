"""`sievepack export`: a finished specimen in the formats other codes read.

Formats (the text of each is made by a pure function, ``*_text``; :func:`export_run` does the I/O):
- ``yade``: one sphere per line, ``x y z r`` in metres, '#' comments: what YADE's
  ``ymport.text(FILE)`` reads.
- ``csv``: ``id,class,radius_m,x_m,y_m,z_m`` (class is the size class, the atom type).
- ``lammps``: a LAMMPS / LIGGGHTS data file, ``atom_style sphere`` (LIGGGHTS: granular), Atoms
  lines ``id type diameter density x y z``, for ``read_data``.
MercuryDPM is not offered: its particle list (``.data``) has a column layout that changed between
versions and that its documentation does not pin down well enough to test against.

``core=True`` keeps only the spheres whose centres lie in the core box of the run's metrics
(2 d_max clear of walls, floor and surface) and writes that box as the domain. Its faces cut
through the packing: they are not periodic, and spheres near them overlap the box's faces.
"""
from __future__ import annotations

import json
from pathlib import Path

import numpy as np

from postproc.dumps import check_spheres, last_frame
from postproc.errors import PostprocError

FORMATS = ("yade", "csv", "lammps")


def _f(v) -> str:
    """A float as the shortest text that reads back to the same number."""
    return repr(float(v))


def yade_text(pos, r, comment: str) -> str:
    lines = [f"# {comment}", "# x y z r (m), for yade.ymport.text"]
    lines += [f"{_f(x)} {_f(y)} {_f(z)} {_f(rr)}" for (x, y, z), rr in zip(pos, r)]
    return "\n".join(lines) + "\n"


def csv_text(ids, types, pos, r) -> str:
    lines = ["id,class,radius_m,x_m,y_m,z_m"]
    lines += [f"{int(i)},{int(t)},{_f(rr)},{_f(x)},{_f(y)},{_f(z)}" for i, t, (x, y, z), rr in zip(ids, types, pos, r)]
    return "\n".join(lines) + "\n"


def lammps_text(ids, types, pos, r, density: float, box, ntypes: int, comment: str) -> str:
    (x0, x1), (y0, y1), (z0, z1) = box
    lines = [f"# {comment}", "", f"{len(r)} atoms", f"{ntypes} atom types", "",
             f"{_f(x0)} {_f(x1)} xlo xhi", f"{_f(y0)} {_f(y1)} ylo yhi", f"{_f(z0)} {_f(z1)} zlo zhi", "",
             "Atoms # sphere", ""]
    lines += [f"{int(i)} {int(t)} {_f(2 * rr)} {_f(density)} {_f(x)} {_f(y)} {_f(z)}"
              for i, t, (x, y, z), rr in zip(ids, types, pos, r)]
    return "\n".join(lines) + "\n"


def read_lammps_atoms(text: str) -> np.ndarray:
    """The Atoms section of a data file written by :func:`lammps_text`, as rows id type diameter density x y z."""
    lines = text.splitlines()
    start = next(k for k, ln in enumerate(lines) if ln.startswith("Atoms")) + 2
    return np.array([[float(v) for v in ln.split()] for ln in lines[start:] if ln.strip()])


def export_run(run_dir, fmt: str, out, core: bool = False, force: bool = False) -> dict:
    """Write the run's final specimen (or its core) as ``fmt`` into ``out``; returns what was written."""
    run_dir, out = Path(run_dir), Path(out)
    if fmt not in FORMATS:
        raise PostprocError(f"--format {fmt!r}: one of {', '.join(FORMATS)}")
    if out.exists() and not force:
        raise PostprocError(f"{out}: exists already; pass --force to replace it (results are never overwritten)")
    if out.exists() and out.is_dir():
        raise PostprocError(f"{out}: is a directory; -o names the file to write")
    try:
        plan = json.loads((run_dir / "plan.json").read_text())
        metrics = json.loads((run_dir / "metrics.json").read_text())
    except FileNotFoundError as exc:
        raise PostprocError(f"{run_dir}: not a finished run ({Path(exc.filename).name} missing)") from None
    except json.JSONDecodeError:
        raise PostprocError(f"{run_dir}: plan.json or metrics.json is damaged") from None
    atoms = check_spheres(last_frame(run_dir / "atoms.dump"), run_dir / "atoms.dump")
    pos = np.column_stack([atoms["x"], atoms["y"], atoms["z"]])
    r, ids, types = atoms["radius"], atoms["id"], atoms["type"]
    box = plan["box"]
    domain = ((0.0, box["width"]), (0.0, box["depth"]), (0.0, box["height"]))
    what = f"{plan.get('name', run_dir.name)}: {len(r)} spheres, final step of {run_dir.name}"
    if core:
        cb = metrics.get("core_box_m")
        if cb is None:
            raise PostprocError(f"{run_dir}: no core box ({metrics.get('core_box_note', 'bed too thin')}); "
                                f"export the whole specimen instead")
        inside = np.all((pos >= [b[0] for b in cb]) & (pos <= [b[1] for b in cb]), axis=1)
        pos, r, ids, types = pos[inside], r[inside], ids[inside], types[inside]
        domain = tuple(tuple(b) for b in cb)
        what = (f"{plan.get('name', run_dir.name)}: core box {cb} of {run_dir.name}, {len(r)} spheres whose centres "
                f"lie in it; the faces cut the packing (not periodic)")
    if fmt == "yade":
        text = yade_text(pos, r, what)
    elif fmt == "csv":
        text = csv_text(ids, types, pos, r)
    else:
        text = lammps_text(ids, types, pos, r, plan["density"], domain, plan["k"], what)
    try:
        out.write_text(text)
    except OSError as exc:
        raise PostprocError(f"{out}: cannot write ({exc.strerror})") from None
    return {"path": str(out), "format": fmt, "spheres": int(len(r)), "core": core, "domain_m": [list(b) for b in domain]}

"""Parsers for LIGGGHTS/LAMMPS text output and plain sphere tables.

* :func:`read_dump` - ``dump custom`` atom frames and ``dump local`` frames (any column
  order, several frames, ``.gz``); each frame a :class:`Frame` with named columns.
* :func:`read_data` - ``write_data`` files of atom_style granular.
* :func:`read_spheres_csv` - a CSV with a header naming x, y, z and r (or radius), metres.

Truncated or corrupt input raises :class:`DumpError` naming the file and line; nothing
silently becomes NaN.
"""
from __future__ import annotations

import gzip
import io
import re
import zlib
from dataclasses import dataclass
from pathlib import Path

import numpy as np
import pandas as pd

from postproc.errors import PostprocError


class DumpError(PostprocError):
    """A dump, data or sphere file that cannot be read; the message names file and line."""


@dataclass
class Frame:
    """One frame: timestep, box bounds ((xlo, xhi), (ylo, yhi), (zlo, zhi)), boundary flags, columns."""

    timestep: int
    box: np.ndarray
    boundary: tuple[str, ...]
    columns: list[str]
    data: np.ndarray

    def __len__(self) -> int:
        return self.data.shape[0]

    def __getitem__(self, name: str) -> np.ndarray:
        try:
            return self.data[:, self.columns.index(name)]
        except ValueError:
            raise KeyError(f"column '{name}' not in this frame (columns: {', '.join(self.columns)})") from None

    def has(self, *names: str) -> bool:
        return all(n in self.columns for n in names)


def _open_text(path: Path) -> str:
    try:
        if path.suffix == ".gz":
            with gzip.open(path, "rt") as fh:
                return fh.read()
        return path.read_text()
    except FileNotFoundError:
        raise DumpError(f"{path}: no such file") from None
    except (OSError, EOFError, UnicodeDecodeError, zlib.error) as exc:
        raise DumpError(f"{path}: cannot read ({exc})") from None


def _block(path: Path, lines: list[str], start: int, n: int, ncol: int, what: str) -> np.ndarray:
    """Parse ``n`` rows of ``ncol`` numbers starting at line index ``start``."""
    if start + n > len(lines):
        raise DumpError(f"{path}: line {len(lines) + 1}: file ends inside a frame "
                        f"({len(lines) - start} of {n} {what} rows present): truncated")
    if n == 0:
        return np.empty((0, ncol))
    chunk = "\n".join(lines[start:start + n])
    try:
        arr = pd.read_csv(io.StringIO(chunk), sep=r"\s+", header=None, engine="c", dtype=np.float64).to_numpy()
    except (ValueError, pd.errors.ParserError):
        arr = None
    if arr is None or arr.shape != (n, ncol) or not np.all(np.isfinite(arr)):
        for i in range(start, start + n):
            cells = lines[i].split()
            if len(cells) != ncol:
                raise DumpError(f"{path}: line {i + 1}: {len(cells)} values, expected {ncol}")
            try:
                vals = [float(c) for c in cells]
            except ValueError:
                raise DumpError(f"{path}: line {i + 1}: a value is not a number: {lines[i].strip()!r}") from None
            if not all(np.isfinite(vals)):
                raise DumpError(f"{path}: line {i + 1}: NaN or infinite value: {lines[i].strip()!r}")
        raise DumpError(f"{path}: line {start + 1}: cannot parse the {what} block")
    return arr


def read_dump(path: str | Path) -> list[Frame]:
    """All frames of a LAMMPS/LIGGGHTS text dump (custom atom dump or local dump)."""
    path = Path(path)
    lines = _open_text(path).splitlines()
    frames: list[Frame] = []
    i = 0
    n_lines = len(lines)
    while i < n_lines:
        if not lines[i].strip():
            i += 1
            continue
        if not lines[i].startswith("ITEM: TIMESTEP"):
            raise DumpError(f"{path}: line {i + 1}: expected 'ITEM: TIMESTEP', got {lines[i][:60]!r}")
        try:
            timestep = int(lines[i + 1].split()[0])
            kind_line = lines[i + 2]
            count = int(lines[i + 3].split()[0])
            box_line = lines[i + 4]
            bounds = [list(map(float, lines[i + 5 + k].split()[:2])) for k in range(3)]
            header = lines[i + 8]
        except (IndexError, ValueError):
            raise DumpError(f"{path}: line {min(i + 9, n_lines)}: frame header truncated or malformed") from None
        if not (kind_line.startswith("ITEM: NUMBER OF ATOMS") or kind_line.startswith("ITEM: NUMBER OF ENTRIES")):
            raise DumpError(f"{path}: line {i + 3}: expected 'ITEM: NUMBER OF ATOMS' or '... ENTRIES'")
        if not box_line.startswith("ITEM: BOX BOUNDS"):
            raise DumpError(f"{path}: line {i + 5}: expected 'ITEM: BOX BOUNDS'")
        if not (header.startswith("ITEM: ATOMS") or header.startswith("ITEM: ENTRIES")):
            raise DumpError(f"{path}: line {i + 9}: expected 'ITEM: ATOMS ...' or 'ITEM: ENTRIES ...'")
        columns = header.split()[2:]
        what = "atom" if header.startswith("ITEM: ATOMS") else "entry"
        data = _block(path, lines, i + 9, count, len(columns), what)
        flags = tuple(box_line.split()[3:6])
        frames.append(Frame(timestep, np.array(bounds), flags, columns, data))
        i += 9 + count
    if not frames:
        raise DumpError(f"{path}: no frames")
    return frames


def last_frame(path: str | Path) -> Frame:
    return read_dump(path)[-1]


def check_spheres(frame: Frame, source) -> Frame:
    """A frame that is a specimen: positive finite radii, each sphere id once; else a DumpError naming the row."""
    if frame.has("radius"):
        bad = np.flatnonzero(~(frame["radius"] > 0))
        if bad.size:
            k = int(bad[0])
            who = f"atom id {int(frame['id'][k])}" if frame.has("id") else f"row {k + 1}"
            raise DumpError(f"{source}: {who}: radius must be positive, got {frame['radius'][k]:g}")
    if frame.has("id"):
        ids, counts = np.unique(frame["id"], return_counts=True)
        if np.any(counts > 1):
            raise DumpError(f"{source}: atom id {int(ids[counts > 1][0])} is listed {int(counts.max())} times; "
                            f"a specimen lists each sphere once")
    if frame.has("x", "y", "z") and len(frame) > 1:
        # two spheres at one centre have no contact normal: a sphere listed twice under two names
        x, y, z = frame["x"], frame["y"], frame["z"]
        order = np.lexsort((z, y, x))  # equal centres end up side by side (a row-wise unique sorts 3x slower)
        xs, ys, zs = x[order], y[order], z[order]
        same = (xs[1:] == xs[:-1]) & (ys[1:] == ys[:-1]) & (zs[1:] == zs[:-1])
        if np.any(same):
            at = int(np.flatnonzero(same)[0])
            k = int(min(order[at], order[at + 1]))
            who = f"atom id {int(frame['id'][k])}" if frame.has("id") else f"row {k + 1}"
            raise DumpError(f"{source}: {who}: another sphere has the same centre; a specimen lists each sphere once")
    return frame


def read_data(path: str | Path) -> Frame:
    """Atoms of a ``write_data`` file (atom_style granular: id type diameter density x y z [ix iy iz])."""
    path = Path(path)
    lines = _open_text(path).splitlines()
    n_atoms, bounds = None, [[0.0, 0.0]] * 3
    for k, line in enumerate(lines[:60]):
        parts = line.split()
        if len(parts) >= 2 and parts[1] == "atoms":
            n_atoms = int(parts[0])
        for axis, tag in enumerate(("xlo", "ylo", "zlo")):
            if len(parts) >= 4 and parts[2] == tag:
                bounds[axis] = [float(parts[0]), float(parts[1])]
    if n_atoms is None:
        raise DumpError(f"{path}: no 'N atoms' line in the header: not a LAMMPS data file")
    try:
        start = next(k for k, line in enumerate(lines) if line.strip().startswith("Atoms")) + 1
    except StopIteration:
        raise DumpError(f"{path}: no 'Atoms' section") from None
    while start < len(lines) and not lines[start].strip():
        start += 1
    ncol = len(lines[start].split()) if start < len(lines) else 0
    if ncol < 7:
        raise DumpError(f"{path}: line {start + 1}: an atom_style granular row needs at least 7 values")
    data = _block(path, lines, start, n_atoms, ncol, "atom")
    cols = ["id", "type", "diameter", "density", "x", "y", "z", "ix", "iy", "iz"][:ncol]
    out = Frame(0, np.array(bounds), ("", "", ""), cols, data)
    radius = out["diameter"] / 2.0
    return Frame(0, out.box, out.boundary, cols + ["radius"], np.column_stack([data, radius]))


def read_spheres_csv(path: str | Path) -> Frame:
    """Spheres from a CSV with a header naming x, y, z and r (or radius); metres."""
    path = Path(path)
    text = _open_text(path)
    first = text.split("\n", 1)[0].rstrip("\r")
    if not first.strip():
        raise DumpError(f"{path}: line 1: a header naming x, y, z and r is required")
    header = [h.strip().lower() for h in first.split(",")]
    aliases = {"r": "radius", "radius_m": "radius", "x_m": "x", "y_m": "y", "z_m": "z"}
    header = [aliases.get(h, h) for h in header]
    missing = [c for c in ("x", "y", "z", "radius") if c not in header]
    if missing:
        raise DumpError(f"{path}: line 1: header lacks {', '.join(missing)} (found: {first.strip()})")
    data = _csv_fast(text, len(header))
    if data is None:
        data = _csv_checked(path, text.splitlines(), header)
    frame = Frame(0, np.zeros((3, 2)), ("", "", ""), header, data)
    if np.any(frame["radius"] <= 0):
        k = int(np.flatnonzero(frame["radius"] <= 0)[0]) + 2
        raise DumpError(f"{path}: line {k}: radius must be positive")
    return frame


_CELL_RE = re.compile(r"\s*[+-]?(?:[0-9]+\.?[0-9]*|\.[0-9]+)(?:[eE][+-]?[0-9]+)?\s*", re.ASCII)


def _csv_fast(text: str, ncol: int) -> np.ndarray | None:
    """All rows at once (pandas' C parser, blank lines skipped), or None when any row needs the line-by-line check."""
    try:
        arr = pd.read_csv(io.StringIO(text), header=None, skiprows=1, engine="c", dtype=np.float64,
                          na_filter=False, skip_blank_lines=True).to_numpy()
    except (ValueError, pd.errors.ParserError, pd.errors.EmptyDataError):
        return None
    if arr.shape[0] == 0:
        return None
    return arr if arr.shape[1] == ncol and np.all(np.isfinite(arr)) else None


def _csv_checked(path: Path, lines: list[str], header: list[str]) -> np.ndarray:
    """Rows one by one, so that the first bad one is named: ASCII decimal numbers only."""
    body = [ln for ln in lines[1:]]
    rows = []
    for k, line in enumerate(body, start=2):
        if not line.strip():
            continue
        cells = line.split(",")
        if len(cells) != len(header):
            raise DumpError(f"{path}: line {k}: {len(cells)} cells but the header has {len(header)}")
        if not all(_CELL_RE.fullmatch(c) for c in cells):
            if any(c.strip().lower() in ("nan", "inf", "-inf", "+inf", "infinity") for c in cells):
                raise DumpError(f"{path}: line {k}: NaN or infinite value")
            raise DumpError(f"{path}: line {k}: a cell is not a number: {line.strip()!r}")
        vals = [float(c) for c in cells]
        if not all(np.isfinite(vals)):
            raise DumpError(f"{path}: line {k}: NaN or infinite value")
        rows.append(vals)
    if not rows:
        raise DumpError(f"{path}: no spheres")
    return np.asarray(rows)


# Column layout of sievepack's contact dump (compute pair/gran/local pos id force force_normal contactArea delta).
CONTACT_COLUMNS = ["x1", "y1", "z1", "x2", "y2", "z2", "id1", "id2", "periodic",
                   "fx", "fy", "fz", "fnx", "fny", "fnz", "area", "delta"]


# Columns of the LAMMPS engine's contact dump (named in the dump): ids, normal force magnitude and
# components on the first sphere, tangential force, x1 - x2, centre distance.
LAMMPS_CONTACT_COLUMNS = ["id1", "id2", "fn", "fnx", "fny", "fnz", "ftx", "fty", "ftz", "dx", "dy", "dz", "dist"]


def read_contacts(path: str | Path, atoms: Frame | None = None) -> Frame:
    """The last frame of a sievepack contact dump, as columns CONTACT_COLUMNS whichever engine wrote it.

    LIGGGHTS' dump holds those columns in that order. The LAMMPS deck names its own
    (LAMMPS_CONTACT_COLUMNS); the centres, periodic flag, overlap and contact area are then
    filled in from ``atoms`` (the atom dump of the same step), and the ids are checked
    against the pair vectors.
    """
    path = Path(path)
    frame = last_frame(path)
    if frame.columns == LAMMPS_CONTACT_COLUMNS:
        if atoms is None:
            raise DumpError(f"{path}: a LAMMPS contact dump needs the atom dump of the same step")
        return _from_lammps(path, frame, atoms)
    if frame.data.shape[1] != len(CONTACT_COLUMNS):
        raise DumpError(f"{path}: {frame.data.shape[1]} columns per contact, expected {len(CONTACT_COLUMNS)} "
                        f"({', '.join(CONTACT_COLUMNS)}) or the LAMMPS deck's ({', '.join(LAMMPS_CONTACT_COLUMNS)})")
    frame.columns = list(CONTACT_COLUMNS)
    return frame


def _from_lammps(path: Path, c: Frame, atoms: Frame) -> Frame:
    ids = atoms["id"].astype(np.int64)
    index = np.full(int(ids.max()) + 1, -1, dtype=np.int64)
    index[ids] = np.arange(len(ids))
    id1, id2 = c["id1"].astype(np.int64), c["id2"].astype(np.int64)
    if np.any(id1 > ids.max()) or np.any(id2 > ids.max()) or np.any(index[id1] < 0) or np.any(index[id2] < 0):
        raise DumpError(f"{path}: contacts name sphere ids that are not in the atom dump")
    i, j = index[id1], index[id2]
    pos = np.column_stack([atoms["x"], atoms["y"], atoms["z"]])
    x1 = pos[i]
    d = np.column_stack([c["dx"], c["dy"], c["dz"]])
    x2 = x1 - d  # the partner's image that touches sphere 1 (differs from its position across a periodic side)
    lengths = atoms.box[:, 1] - atoms.box[:, 0]
    wrap = np.array([b.startswith("p") for b in atoms.boundary] + [False] * (3 - len(atoms.boundary)))[:3]
    shift = np.zeros_like(d)
    diff = x2 - pos[j]
    shift[:, wrap] = np.round(diff[:, wrap] / lengths[wrap])
    residual = np.abs(diff - shift * lengths)
    tol = 1e-9 * max(float(np.max(lengths)), 1e-12)
    if np.any(residual > tol):
        k = int(np.flatnonzero(np.any(residual > tol, axis=1))[0])
        raise DumpError(f"{path}: entry {k + 1}: ids {id1[k]} and {id2[k]} do not match the pair's separation "
                        f"(the id and force computes disagree)")
    periodic = np.any(shift != 0, axis=1)
    r1, r2 = atoms["radius"][i], atoms["radius"][j]
    dist = c["dist"]
    # Geometric overlap circle: a^2 = r1^2 - ((dist^2 + r1^2 - r2^2) / (2 dist))^2.
    a2 = np.maximum(r1 ** 2 - ((dist ** 2 + r1 ** 2 - r2 ** 2) / (2 * dist)) ** 2, 0.0)
    fn = np.column_stack([c["fnx"], c["fny"], c["fnz"]])
    ft = np.column_stack([c["ftx"], c["fty"], c["ftz"]])
    data = np.column_stack([x1, x2, id1, id2, periodic.astype(float), fn + ft, fn, np.pi * a2, r1 + r2 - dist])
    return Frame(c.timestep, c.box, c.boundary, list(CONTACT_COLUMNS), data)

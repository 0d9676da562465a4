"""Sieve tables: one loader for CSV files and for rows inlined in a scene file.

A table is a list of sieves, each with a size (opening, stored in metres) and the
percentage of the sample's mass passing it (0-100). Internally sieves are sorted by
ascending size, so "interval k" is the material retained between sieve k and k+1.
"""
from __future__ import annotations

import csv
import math
import re
from dataclasses import dataclass, field
from pathlib import Path
from typing import Iterable, Mapping, Sequence

import numpy as np

from gsd.errors import GsdInputError
from gsd.sieves import looks_like_designation, sieve_opening_m

UNIT_TO_M = {"m": 1.0, "mm": 1e-3, "in": 0.0254}

_SIZE_PREFIXES = ("size", "diameter", "opening", "d")
_PASSING_NAMES = ("passing_mass", "percent_passing", "passing", "pct_passing",
                  "passing_percent", "percent_passing_mass", "passing_pct")
_SIEVE_NAMES = ("sieve", "sieve_id", "designation", "sieve_designation")


@dataclass(frozen=True)
class SieveTable:
    """A validated sieve analysis.

    Attributes
    ----------
    sizes_m : ascending sieve openings, metres.
    passing_mass : percent of mass passing each sieve (0-100), non-decreasing.
    labels : the sieve designation or size as written by the user, per sieve.
    source : file name or scene key the table came from (used in messages).
    fines_percent : mass percent passing the finest sieve; this material has no lower
        size bound, so distributions represent only the retained (100 - fines) percent.
    warnings : human-readable notes about anything the loader did or noticed.
    """

    sizes_m: np.ndarray
    passing_mass: np.ndarray
    labels: tuple[str, ...]
    source: str
    fines_percent: float = 0.0
    warnings: tuple[str, ...] = field(default_factory=tuple)

    @property
    def interval_mass_fractions(self) -> np.ndarray:
        """Mass fraction (0-1) of the retained material in each interval [size_k, size_k+1]."""
        retained = np.diff(self.passing_mass)
        return retained / retained.sum()

    @property
    def d_min(self) -> float:
        """Smallest diameter of the retained material, metres (lower edge of the first non-empty interval)."""
        k = np.flatnonzero(np.diff(self.passing_mass) > 0)[0]
        return float(self.sizes_m[k])

    @property
    def d_max(self) -> float:
        """Largest diameter of the retained material, metres (upper edge of the last non-empty interval)."""
        k = np.flatnonzero(np.diff(self.passing_mass) > 0)[-1]
        return float(self.sizes_m[k + 1])


def _size_column(header: Sequence[str], units: str | None, where: str) -> tuple[str | None, float | None]:
    """Pick the size column and its unit factor from the header (or from --units)."""
    for name in header:
        low = name.lower()
        for prefix in _SIZE_PREFIXES:
            for unit, factor in UNIT_TO_M.items():
                if low == f"{prefix}_{unit}":
                    if units is not None and units != unit:
                        raise GsdInputError(
                            f"{where}: column '{name}' says the sizes are in {unit} but --units says {units}")
                    return name, factor
    for name in header:
        if name.lower() in _SIZE_PREFIXES:
            if units is None:
                raise GsdInputError(
                    f"{where}: column '{name}' has no unit; name it size_mm, size_m or size_in, or pass --units")
            if units not in UNIT_TO_M:
                raise GsdInputError(f"{where}: unknown unit '{units}' (use one of {', '.join(UNIT_TO_M)})")
            return name, UNIT_TO_M[units]
    return None, None


def _size_names(header: Sequence[str]) -> list[str]:
    units = [f"{p}_{u}" for p in _SIZE_PREFIXES for u in UNIT_TO_M]
    return [h for h in header if h.lower() in units or h.lower() in _SIZE_PREFIXES]


def _find(header: Sequence[str], names: Iterable[str]) -> str | None:
    lowered = {h.lower(): h for h in header}
    for n in names:
        if n in lowered:
            return lowered[n]
    return None


def table_from_records(records: Sequence[Mapping[str, object]], source: str,
                       line_numbers: Sequence[int] | None = None, units: str | None = None,
                       normalize: bool = False, row_word: str = "line") -> SieveTable:
    """Validate rows (dicts of column name to cell) into a SieveTable.

    This is the one loader behind CSV files and inline scene tables; ``row_word`` and
    ``line_numbers`` only change how a row is named in error messages.
    """
    if units is not None and units not in UNIT_TO_M:
        raise GsdInputError(f"{source}: unknown unit '{units}' (use one of {', '.join(UNIT_TO_M)})")
    if not records:
        raise GsdInputError(f"{source}: the sieve table has no rows")
    if len(records) > MAX_ROWS:
        raise GsdInputError(f"{source}: {len(records)} rows; a sieve analysis has at most {MAX_ROWS} sieves "
                            f"(a laser-diffraction curve about 100 bins): thin the table to the sieves you measured")
    header = list(records[0].keys())
    for kind, names in (("size", _size_names(header)), ("percent-passing", [h for h in header if h.lower() in _PASSING_NAMES]),
                        ("sieve", [h for h in header if h.lower() in _SIEVE_NAMES])):
        if len(names) > 1:
            raise GsdInputError(f"{source}: {len(names)} {kind} columns ({', '.join(names)}); keep one")
    size_col, factor = _size_column(header, units, source)
    sieve_col = _find(header, _SIEVE_NAMES)
    pass_col = _find(header, _PASSING_NAMES)
    if pass_col is None:
        raise GsdInputError(
            f"{source}: no percent-passing column (name it one of: {', '.join(_PASSING_NAMES)}); "
            f"columns found: {', '.join(header)}")
    if size_col is None and sieve_col is None:
        raise GsdInputError(
            f"{source}: no size column (size_mm, size_m, size_in) and no sieve column to look sizes up from; "
            f"columns found: {', '.join(header)}")
    lines = list(line_numbers) if line_numbers is not None else list(range(1, len(records) + 1))

    sizes, passing, labels, where = [], [], [], []
    for rec, line in zip(records, lines):
        at = f"{source}: {row_word} {line}"
        label = str(rec.get(sieve_col, "")).strip() if sieve_col else ""
        if size_col is not None and str(rec.get(size_col, "")).strip() != "":
            size = _number(rec.get(size_col), f"{at}: column '{size_col}'") * factor
            label = label or str(rec.get(size_col)).strip()
        else:
            if not label:
                raise GsdInputError(f"{at}: neither a size nor a sieve designation is given")
            size = sieve_opening_m(label)
            if size is None:
                hint = "a known ASTM E11 sieve" if looks_like_designation(label) else "a sieve designation such as #200 or 3/8in"
                raise GsdInputError(f"{at}: column '{sieve_col}' value '{label}' is not {hint}")
        if not size > 0:
            raise GsdInputError(f"{at}: size must be positive, got {size:g} m")
        if not MIN_SIZE_M <= size <= MAX_SIZE_M:
            raise GsdInputError(f"{at}: size {size:g} m is outside {MIN_SIZE_M:g}-{MAX_SIZE_M:g} m, no sieve's opening; "
                                f"check the unit of the size column")
        p = _number(rec.get(pass_col), f"{at}: column '{pass_col}'")
        if not 0.0 <= p <= 100.0:
            raise GsdInputError(f"{at}: column '{pass_col}' value {p:g} is outside 0-100 %")
        sizes.append(size), passing.append(p), labels.append(label), where.append(at)

    order = np.argsort(sizes, kind="stable")
    sizes_a = np.asarray(sizes)[order]
    pass_a = np.asarray(passing)[order]
    labels_s = tuple(labels[i] for i in order)
    where_s = [where[i] for i in order]
    for k in range(1, len(sizes_a)):
        if math.isclose(sizes_a[k], sizes_a[k - 1], rel_tol=1e-12):
            raise GsdInputError(f"{where_s[k]}: duplicate size {sizes_a[k]:g} m (also at {where_s[k - 1].split(': ', 1)[1]})")
        if pass_a[k] < pass_a[k - 1]:
            raise GsdInputError(
                f"{where_s[k]}: percent passing {pass_a[k]:g} at {sizes_a[k]*1e3:g} mm is less than "
                f"{pass_a[k - 1]:g} at the smaller sieve {sizes_a[k - 1]*1e3:g} mm "
                f"({where_s[k - 1].split(': ', 1)[1]}); passing must not decrease as size grows")
    if len(sizes_a) < 2 or not np.any(np.diff(pass_a) > 0):
        raise GsdInputError(
            f"{source}: need at least two sieves bounding a non-empty interval "
            f"(some mass retained between two sieves); got {len(sizes_a)} sieve(s)")

    warnings = []
    if pass_a[-1] < 100.0:
        if not normalize:
            raise GsdInputError(
                f"{where_s[-1]}: the coarsest sieve ({labels_s[-1]}) passes {pass_a[-1]:g} %, not 100 %; "
                f"{100 - pass_a[-1]:g} % of the mass has no upper size bound. Add a coarser sieve, "
                f"or pass --normalize to rescale the curve so the coarsest sieve passes 100 %")
        warnings.append(f"normalized: passing rescaled by 100/{pass_a[-1]:g} so that the coarsest sieve passes 100 %")
        pass_a = pass_a * (100.0 / pass_a[-1])
    fines = float(pass_a[0])
    if fines > 0:
        warnings.append(
            f"fines: {fines:g} % of the mass passes the finest sieve ({labels_s[0]}) and has no lower size bound; "
            f"the distribution represents the retained {100 - fines:g} % only")
    return SieveTable(sizes_a, pass_a, labels_s, source, fines, tuple(warnings))


_NUMBER_RE = re.compile(r"[+-]?(?:[0-9]+\.?[0-9]*|\.[0-9]+)(?:[eE][+-]?[0-9]+)?", re.ASCII)
MIN_SIZE_M, MAX_SIZE_M = 1e-7, 1.0  # 0.1 um (clay) to 1 m (beyond boulders): anything else is a unit slip
MAX_TABLE_BYTES = 10 * 2 ** 20
MAX_ROWS = 200


def _number(cell: object, where: str) -> float:
    if isinstance(cell, bool):
        raise GsdInputError(f"{where} value {cell!r} is not a number")
    if isinstance(cell, (int, float)):
        value = float(cell)
    else:
        text = "" if cell is None else str(cell).strip().rstrip("%").strip()
        # float() also takes '5_0', full-width and Arabic-Indic digits, 'inf' and 'nan': a table holds none of them.
        if not _NUMBER_RE.fullmatch(text):
            shown = text if len(text) <= 40 else text[:40] + "..."
            raise GsdInputError(f"{where} value '{shown}' is not a number (plain digits, a point, an optional exponent)")
        value = float(text)
    if not math.isfinite(value):
        raise GsdInputError(f"{where} value '{cell}' is not a finite number")
    return value


def _is_comment(line: str) -> bool:
    """'#' starts a comment, except where the line's first cell is a sieve name such as #200."""
    text = line.lstrip()
    return text.startswith("#") and not looks_like_designation(text.split(",", 1)[0])


def load_table(path: str | Path, units: str | None = None, normalize: bool = False) -> SieveTable:
    """Read a sieve-table CSV (header required; lines starting with '#' that do not start with a sieve name are comments)."""
    path = Path(path)
    try:
        if not path.exists():
            raise GsdInputError(f"{path}: no such sieve-table file")
        if not path.is_file():  # a FIFO or a device such as /dev/zero would never end
            raise GsdInputError(f"{path}: not a regular file; a sieve table is a CSV file")
        if path.stat().st_size > MAX_TABLE_BYTES:
            raise GsdInputError(f"{path}: {path.stat().st_size / 2 ** 20:.0f} MiB, larger than any sieve table "
                                f"({MAX_TABLE_BYTES // 2 ** 20} MiB at most)")
        text = path.read_text(encoding="utf-8-sig")
    except ValueError as exc:  # a NUL in the path
        raise GsdInputError(f"{str(path)!r}: not a usable file name ({exc})") from None
    except (OSError, UnicodeDecodeError) as exc:
        raise GsdInputError(f"{path}: cannot read the sieve table ({exc})") from None
    numbered = [(i + 1, line) for i, line in enumerate(text.splitlines())
                if line.strip() and not _is_comment(line)]
    if not numbered:
        raise GsdInputError(f"{path}: the file is empty")
    try:
        rows = list(csv.reader([line for _, line in numbered]))
    except csv.Error as exc:  # a cell over the csv module's field limit, a NUL byte
        raise GsdInputError(f"{path}: not a readable CSV ({exc})") from None
    header = [h.strip() for h in rows[0]]
    seen = [h for h in header if h]
    twice = sorted({h for h in seen if seen.count(h) > 1})
    if twice:  # a dict keeps only the last of two equal names: the other column would be ignored
        raise GsdInputError(f"{path}: line {numbered[0][0]}: column {twice[0]!r} appears {seen.count(twice[0])} times "
                            f"in the header; a table has one column of each")
    records, lines = [], []
    for (line_no, _), row in zip(numbered[1:], rows[1:]):
        if len(row) != len(header):
            raise GsdInputError(f"{path}: line {line_no}: {len(row)} cells but the header has {len(header)}")
        records.append(dict(zip(header, (c.strip() for c in row))))
        lines.append(line_no)
    return table_from_records(records, str(path), lines, units, normalize)


def table_from_rows(rows: Sequence[object], source: str, units: str | None = None,
                    normalize: bool = False) -> SieveTable:
    """Inline rows from a scene file: a list of tables ``{size_mm=.., passing=..}`` or of pairs ``[size, passing]``.

    Pairs take their first cell as a size in ``units`` (or as a sieve name if it is a string).
    """
    records = []
    for i, row in enumerate(rows, start=1):
        if isinstance(row, Mapping):
            records.append(dict(row))
        elif isinstance(row, (list, tuple)) and len(row) == 2:
            first, second = row
            if isinstance(first, str) and looks_like_designation(first):
                records.append({"sieve": first, "passing": second})
            else:
                records.append({"size": first, "passing": second})
        else:
            raise GsdInputError(f"{source}: row {i}: expected {{size_mm = .., passing = ..}} or [size, passing], got {row!r}")
    keys = set().union(*(r.keys() for r in records)) if records else set()
    for r in records:
        for k in keys:
            r.setdefault(k, "")
    if any("size" in r and r["size"] != "" for r in records) and units is None:
        raise GsdInputError(f"{source}: rows given as [size, passing] need units (set gsd.units = 'mm', 'm' or 'in')")
    return table_from_records(records, source, None, units, normalize, row_word="row")

"""The `sievepack gsd ...` subcommands as Python functions (the CLI only parses arguments and prints)."""
from __future__ import annotations

from pathlib import Path

import numpy as np

from gsd.classify import classify, table_grading
from gsd.convert import check_rule, convert
from gsd.discrete import Discretisation, discretise, smallest_k
from gsd.grading import grading_metrics
from gsd.sample import count_bound_pp, sample_diameters, stratified_diameters
from gsd.table import SieveTable, load_table
from sievepack.distribution import liggghts_distribution
from sievepack.errors import SievepackError
from sievepack.scene import SCHEMA


def gsd_convert(table: SieveTable, rule: str = "uniform-diameter") -> dict:
    """Table 2 style: per sieve, size (m), percent passing by mass and by number, plus grading metrics."""
    out = convert(table, check_rule(rule))
    out["grading"] = {k: v for k, v in grading_metrics(table).items() if k != "sieves"}
    return out


def format_convert(result: dict) -> str:
    lines = [f"# {result['source']}: rule {result['rule']}",
             f"{'sieve':>8} {'size (mm)':>10} {'% passing (mass)':>17} {'% passing (number)':>19}"]
    for s in result["sieves"]:
        lines.append(f"{s['sieve']:>8} {s['size_m'] * 1e3:10.4g} {s['passing_mass']:17.2f} {s['passing_number']:19.2f}")
    g = result["grading"]
    fmt = lambda v, scale=1.0: "n/a" if v is None else f"{v * scale:.4g}"  # noqa: E731
    lines.append("# D10 {} mm, D30 {} mm, D50 {} mm, D60 {} mm, Cu {}, Cc {}, d_max/d_min {}".format(
        fmt(g["D10"], 1e3), fmt(g["D30"], 1e3), fmt(g["D50"], 1e3), fmt(g["D60"], 1e3),
        fmt(g["Cu"]), fmt(g["Cc"]), fmt(g["size_ratio"])))
    lines += [f"# note: {w}" for w in result["warnings"]]
    return "\n".join(lines)


def gsd_sample(table: SieveTable, n: int, seed: int, stratified: bool = False,
               rule: str = "uniform-diameter") -> tuple[np.ndarray, float | None]:
    """``n`` sphere diameters (m); the worst interval mass-share deviation (pp) when stratified."""
    if not 1 <= n <= MAX_SAMPLE:
        raise SievepackError(f"-n must be within 1..{MAX_SAMPLE:.0e} (one radius per line), got {n}")
    if seed < 0:
        raise SievepackError(f"--seed must be a whole number >= 0, got {seed}")
    check_rule(rule)
    if stratified:
        return stratified_diameters(table, n, seed, rule)
    return sample_diameters(table, n, seed, rule), None


DEFAULT_TOLERANCES_PP = (5.0, 2.0, 1.0, 0.5)
MAX_SAMPLE = 10 ** 7  # radii per `gsd sample`: 10^7 lines is already 160 MB of text


def sample_n_lines(table: SieveTable, n: int, rule: str, tolerances=None) -> list[str]:
    """What whole spheres cost: this sample's bound at the sieves, a run's, and the N each tolerance needs."""
    check_rule(rule)
    run_k = smallest_k(table, SCHEMA["gsd"]["tolerance"][0], rule)
    lines = [f"# whole spheres: a stratified sample of {n} is within {count_bound_pp(table, n, rule):.3g} pp of the "
             f"table's mass passing at every sieve (spheres at their interval's mean mass)",
             f"# a run of {n} spheres (the default {run_k.k} classes) deposits within "
             f"{run_k.bound_at_sieves_pp(n, 100.0 - table.fines_percent):.3g} pp of it at every sieve"]
    return lines + templates_n_lines(run_k, table, tolerances)


def templates_n_lines(disc: Discretisation, table: SieveTable, tolerances=None) -> list[str]:
    """The N each tolerance needs with these K classes (their discretisation error at the sieves comes on top)."""
    retained = 100.0 - table.fines_percent
    lines = []
    for tol in tolerances or DEFAULT_TOLERANCES_PP:
        need = disc.n_for(tol, retained)
        if need is None:
            lines.append(f"# for {tol:g} pp at the sieves: not reachable with {disc.k} classes "
                         f"({disc.deviation_at_sieves_pp.max():.3g} pp from the classes alone); use more classes")
        else:
            lines.append(f"# for {tol:g} pp at the sieves: a run needs N >= {need} spheres with these {disc.k} classes")
    return lines


def write_radii(path: str | Path, diameters_m: np.ndarray) -> Path:
    """One radius per line in metres, with a header, refusing to overwrite."""
    path = Path(path)
    if path.exists():
        raise SievepackError(f"{path}: exists already; choose another -o (results are never overwritten)")
    try:
        np.savetxt(path, diameters_m / 2.0, fmt="%.9e", header="radius_m", comments="")
    except OSError as exc:
        raise SievepackError(f"{path}: cannot write the radii ({exc.strerror})") from None
    return path


def read_radii(path: str | Path) -> np.ndarray:
    """Diameters (m) from a radii file written by :func:`write_radii` (one radius_m per line, header)."""
    path = Path(path)
    try:
        lines = path.read_text().split()
    except OSError as exc:
        raise SievepackError(f"{path}: cannot read the radii file ({exc})") from None
    if not lines or lines[0] != "radius_m":
        raise SievepackError(f"{path}: line 1: expected the header 'radius_m'")
    out = []
    for i, cell in enumerate(lines[1:], start=2):
        try:
            r = float(cell)
        except ValueError:
            raise SievepackError(f"{path}: line {i}: '{cell}' is not a number") from None
        if not r > 0:
            raise SievepackError(f"{path}: line {i}: radius must be positive, got {cell}")
        out.append(r)
    if not out:
        raise SievepackError(f"{path}: no radii")
    return 2.0 * np.asarray(out)


def gsd_templates(table: SieveTable, classes: int | None = None, tolerance: float | None = None,
                  rule: str = "uniform-diameter", density: float = 2600.0, seed: int = 1) -> tuple[Discretisation, str]:
    """The discretisation (chosen by K or by the smallest K meeting ``tolerance`` pp) and its LIGGGHTS lines."""
    if (classes is None) == (tolerance is None):
        raise SievepackError("give exactly one of --classes K or --tolerance T")
    if not 1.0 <= density <= 1e5:  # nan fails too
        raise SievepackError(f"--density must be within 1..1e5 kg/m^3, got {density:g}")
    disc = discretise(table, classes, rule) if classes is not None else smallest_k(table, tolerance, rule)
    return disc, liggghts_distribution(disc, table.source, density, seed)


def gsd_plot(table: SieveTable, out: str | Path, radii_file: str | Path | None = None) -> Path:
    from postproc.plots import grading_plot  # matplotlib only when plotting

    out = Path(out)
    if out.suffix.lower() != ".png":
        raise SievepackError(f"-o {out}: the plot is a PNG; name a file ending in .png")
    if out.exists():
        raise SievepackError(f"{out}: exists already; choose another -o (results are never overwritten)")
    if not out.parent.is_dir():
        raise SievepackError(f"{out}: the folder {out.parent} does not exist")
    diam = read_radii(radii_file) if radii_file else None
    try:
        return grading_plot(table, out, diam, label=Path(radii_file).name if radii_file else "sample")
    except OSError as exc:
        raise SievepackError(f"{out}: cannot write the plot ({exc.strerror})") from None


__all__ = ["load_table", "gsd_convert", "gsd_sample", "gsd_templates", "gsd_plot", "read_radii", "write_radii"]


def gsd_classify(table: SieveTable) -> dict:
    """USCS and AASHTO classes of the table's curve (gsd.classify): what the grading decides, and what it cannot."""
    return classify(table_grading(table))


def format_classification(result: dict, source: str) -> str:
    u, a, g = result["uscs"], result["aashto"], result["grading"]
    pct = lambda v: "n/a" if v is None else f"{v:.1f} %"  # noqa: E731
    num = lambda v: "n/a" if v is None else f"{v:.3g}"  # noqa: E731
    lines = [f"# {source}: classification from the grading alone",
             f"passing No. 200 (0.075 mm) {pct(g['p200'])}, No. 40 (0.425 mm) {pct(g['p40'])}, "
             f"No. 10 (2.00 mm) {pct(g['p10'])}, No. 4 (4.75 mm) {pct(g['p4'])}; Cu {num(g['cu'])}, Cc {num(g['cc'])}",
             f"USCS (ASTM D2487): {u['symbol'] or 'n/a'}" + (f", {u['name']}" if u.get("name") else ""),
             f"AASHTO (M 145): {a['group'] or 'n/a'}"]
    for system, part in (("USCS", u), ("AASHTO", a)):
        if part.get("needs"):
            lines.append(f"# {system} needs: {part['needs']}")
    return "\n".join(lines)


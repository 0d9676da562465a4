"""`make paper`: the results of every study gathered into one report, set against the paper.

`sievepack paper [--scale full|quick]` reads the finished points of studies/{batch,count,
height,ratio,gsd}.toml (it runs nothing: `make paper` runs the studies first) and writes
docs/paper[-quick]/: report.md, one PNG per study and metric (ours as mean +- std over
seeds, the paper's printed values on the same axes), the RDF and grading overlays, and
points.csv with every point and seed. Points not run yet are listed as missing, not hidden.
"""
from __future__ import annotations

import csv
import json
import platform
import time
from datetime import datetime
from pathlib import Path

import numpy as np

from sievepack.errors import SievepackError
from sievepack.scene import REPO
from sievepack.study import (PAPER_RESULTS, _row, load_study, paper_values, point_name, point_result, study_dir,
                             summarise, value_label)

STUDY_FILES = ["batch", "count", "height", "ratio", "gsd"]

# Why our numbers differ from the paper's, per study: what the method explains; _trend adds the measured figures.
METHOD_NOTES = {
    "study-batch": (
        "Same trend as the paper: porosity rises with the batch size (arching of spheres dropped together). "
        "Our Eq. 15 level (h_ave from the mean height of the sphere tops) is 0.06 below the paper's at both "
        "printed points; with h_ave at the highest sphere top ('max') ours is within 0.005 of both (1 % and "
        "20 %). So the paper's h_ave behaves like the top of the bed, not its mean surface; see the common "
        "notes. Coordination falls with the batch size, as in the paper's Fig. 6."),
    "study-count": (
        "The paper's porosity falls with N; ours with h_ave at the mean height of the sphere tops rises, and "
        "with h_ave at the highest sphere top it falls, as the paper's does: surface roughness is a large "
        "share of a thin bed (at N = 1000 the 1.0 x 0.3 m box holds a bed about 2.4 diameters deep), so the "
        "definition decides the trend there. With the highest top, ours is within 0.01 of the paper's at "
        "N = 5000 and 0.03 below it at 20000, where the mean-top value is 0.04 below. "
        "The bulk (core-box and Voronoi) porosity rises slowly with N: the 4 m drop height is fixed, so the "
        "deeper the bed the shorter the last batches fall onto it (the height study shows that shorter falls "
        "pack looser). Coordination agrees with the paper within the seed spread. At N = 1000 the RDF shows "
        "crystal peaks (sqrt(2), sqrt(3), 2, sqrt(5) d): mono spheres order on the flat floor, and a bed that "
        "thin is mostly that floor layer. The horizontal fabric anisotropy is 2-4x the paper's and falls with N "
        "as the paper's does; the 0.3 m deep box puts about 40 % of the spheres within two diameters of a "
        "y-wall, where frictionless walls layer them, and we take every contact into the tensor (the paper does "
        "not say whether it excluded the walls' neighbourhood). That explanation is a likely cause, not measured."),
    "study-height": (
        "The paper reports only a trend (porosity falls as the drop height rises, no threshold over 40-164 "
        "diameters) and prints no values."),
    "study-ratio": (
        "The paper prints only trends for two-size mixes. Its size ratios are written as 4:5, 3:5 and 2:4; "
        "we take them as small:large radius with the large radius at the paper's mean radius, half and half "
        "by number. The paper also varies N per ratio; this study keeps N = 5000. The 'max' porosity of the "
        "smaller ratios is not a packing value: at the stop a small sphere was still flying above the bed "
        "(`spheres_without_contact` counts the spheres touching nothing), and the highest top is its. The S_c "
        "stop, a ratio of means as in YADE, lets a few light spheres bounce; `stop.all_in_contact` waits for "
        "them (README, The stop)."),
    "study-gsd": (
        "The achieved grading is limited by counting, not by the solver: spheres keep their sizes, and a "
        "finished run keeps every sphere (a run that lost one fails and is listed above), so the specimen's "
        "curve differs from the target only through the random draw of sizes by number. The coarsest "
        "interval holds 20-70 % of the mass in fewer than 1 % of the spheres, so at 3000 spheres a few "
        "coarse grains more or less move the curve by several percentage points, and the error varies more "
        "between seeds than between soils. The beds are thinner than the largest grain (h_ave 0.3-0.6 d_max, "
        "3-5 mean diameters) with 7-13 % rattlers: "
        "grading specimens, not yet representative volumes."),
}


def _trend(study: dict, summary: list[dict]) -> str:
    """One measured sentence per metric: its value at the first and the last swept value."""
    first, last = summary[0], summary[-1]
    parts = []
    for m in study["metrics"]:
        a, b = first[m + "_mean"], last[m + "_mean"]
        if a is not None and b is not None:
            parts.append(f"{m} {a:.4g} at {first['value']} and {b:.4g} at {last['value']}")
    return ("Measured: " + "; ".join(parts) + ".") if parts else ""


COMMON_NOTES = """\
Causes shared by every study, with what each is measured to do:

- **h_ave (Eq. 15)** explains most of the gap. The paper does not define the "average height of the
  specimen". Our `porosity_paper` takes the mean height of the bed's top surface over a grid of columns
  (sphere tops); `porosity_by_surface.max.porosity` takes the single highest sphere top. With the latter,
  ours is within 0.005 of the paper's two batch points and 0.01 of its N = 5000 point, so the paper's
  numbers behave like a bed height taken at its top. The core-box and Voronoi porosities avoid the
  surface altogether and are the bulk values a user should quote.
- **Damping.** YADE's local damping (0.2 on forces and moments) is replaced by contact dashpots with the
  same restitution (0.816), because LIGGGHTS has no local damping. Local damping also slows spheres in free
  fall and while they roll. On 2000 spheres `material.damping_model = "local"` gave porosity 0.421 against
  0.402 with dashpots (docs/accuracy.md): a second-order difference here, looser by 0.02.
- **Walls.** The box is frictionless, as in the paper (Table 1). Mono spheres on a flat floor and
  frictionless walls order in layers near them; the core box is 2 d_max clear of them.
- **Moment damping and rolling.** No rolling resistance in either code; YADE's moment damping has no
  counterpart here.
"""


def _gather(study: dict) -> tuple[list[dict], dict]:
    """Rows of every point (missing ones marked) and the study's time bookkeeping."""
    out = study_dir(study)
    rows, wall, starts, ends = [], 0.0, [], []
    for v in study["values"]:
        for s in study["seeds"]:
            point = out / f"{point_name(v)}-s{s}"
            m = point_result(study, v, s) or {"stable": False, "failed": _why_missing(point)}
            rows.append(_row(study, v, s, m))
            wall += m.get("wall_s") or 0.0
            man = point / "manifest.json"
            if m.get("stable") and man.exists():
                info = json.loads(man.read_text())
                if info.get("started") and info.get("finished"):
                    starts.append(datetime.fromisoformat(info["started"]))
                    ends.append(datetime.fromisoformat(info["finished"]))
    for r in rows:
        r["value"] = value_label(r["value"])
    span = (max(ends) - min(starts)).total_seconds() if starts else 0.0
    return rows, {"solver_s": wall, "span_s": span, "done": sum(bool(r["stable"]) for r in rows), "total": len(rows)}


def _why_missing(point: Path) -> str:
    """Why a point has no result: the solver's verdict when it ran (judged again from its log), else not run."""
    from sievepack.errors import USER_ERRORS
    from sievepack.logparse import parse_log
    from sievepack.runner import judge

    if not (point / "stdout.txt").exists() or not (point / "plan.json").exists():
        return "not run yet"
    summary = parse_log((point / "stdout.txt").read_text())
    if not summary.ended and not summary.errors:
        return "not finished: still running, or stopped before the end of its deck"
    try:
        judge(summary, json.loads((point / "plan.json").read_text()), point, 0.0)
    except USER_ERRORS as exc:
        return str(exc)
    return "ran, but its metrics are missing or from another scene; rerun the study"


def _fmt(x, f=".3f") -> str:
    return "" if x is None else format(x, f)


def _rdf_curves(study: dict) -> dict:
    from postproc.dumps import last_frame
    from postproc.metrics import rdf

    curves = {}
    for v in study["values"]:
        for s in study["seeds"]:
            point = study_dir(study) / f"{point_name(v)}-s{s}"
            m = point_result(study, v, s)
            if not m:
                continue
            fr = last_frame(point / "atoms.dump")
            pos = np.column_stack([fr["x"], fr["y"], fr["z"]])
            (x0, x1), (y0, y1) = m["footprint_m"]
            g = rdf(pos, fr["radius"], ((x0, x1), (y0, y1)), m["floor_z_m"], m["floor_z_m"] + m["h_ave_m"])
            curves[f"N = {v}, seed {s}"] = (g["r_over_d"], g["g"])
            break
    return curves


def _grading_sets(study: dict) -> dict:
    from gsd.table import load_table
    from postproc.dumps import last_frame

    soils = {}
    for v in study["values"]:
        table, specimens = None, []
        for s in study["seeds"]:
            point = study_dir(study) / f"{point_name(v)}-s{s}"
            m = point_result(study, v, s)
            if not m or "table" not in m.get("gsd", {}):
                continue
            table = table or load_table(m["gsd"]["table"])
            specimens.append(2 * last_frame(point / "atoms.dump")["radius"] / m["gsd"].get("size_scale", 1.0))
        if table is not None:
            soils[point_name(v)] = (table, specimens)
    return soils


def build_paper(scale: str = "full", out: Path | None = None) -> Path:
    """Write the combined report; returns the path of report.md."""
    from postproc.plots import grading_overlay_plot, rdf_overlay_plot, study_plot

    t0 = time.perf_counter()
    out = Path(out) if out else REPO / "docs" / ("paper" if scale == "full" else "paper-quick")
    out.mkdir(parents=True, exist_ok=True)
    all_rows, sections, comparison, bookkeeping = [], [], [], {}
    for name in STUDY_FILES:
        study = load_study(REPO / "studies" / f"{name}.toml", scale)
        rows, book = _gather(study)
        bookkeeping[study["name"]] = book
        summary = summarise(study, rows)
        paper = paper_values(study)
        for r in rows:
            all_rows.append({"study": study["name"], **r})
        lines = [f"## {study['name']}: {study['key']}", "",
                 f"{book['done']} of {book['total']} points complete ({len(study['seeds'])} seeds per value); "
                 f"solver time {book['solver_s'] / 60:.1f} min.", ""]
        numeric = all(isinstance(r["value"], (int, float)) for r in summary)
        for metric in study["metrics"]:
            if all(r[metric + "_mean"] is None for r in summary):
                continue
            png = study_plot(out / f"{study['name']}-{metric}.png", study["key"], metric, summary, paper.get(metric),
                             log_x=numeric and name == "count")
            lines += [f"![{metric} against {study['key']}]({png.name})", ""]
        lines += ["| value | " + " | ".join(study["metrics"]) + " | stable |",
                  "|---" * (len(study["metrics"]) + 2) + "|"]
        for r in summary:
            cells = [f"{_fmt(r[m + '_mean'], '.4g')} +- {_fmt(r[m + '_std'], '.2g')}" for m in study["metrics"]]
            lines.append(f"| {r['value']} | " + " | ".join(cells) + f" | {r['stable']}/{r['runs']} |")
            if any(r[m + "_paper"] is not None for m in study["metrics"]):
                # Where the paper printed a value, every quantity of the point is set beside it.
                for metric in study["metrics"]:
                    comparison.append((study["name"], metric, r["value"], r[metric + "_paper"], r[metric + "_mean"],
                                       r[metric + "_std"], r[metric + "_diff"],
                                       study["definitions"].get(metric, "README, Metrics")))
        if name == "count" and book["done"]:
            png = rdf_overlay_plot(out / "study-count-rdf.png", _rdf_curves(study))
            lines += ["", f"![g(r) per N]({png.name})", "",
                      "The paper (Fig. 8) finds the split second peak at sqrt(3) d and 2 d and no clear difference "
                      "between N = 1000 and 20000."]
        if name == "gsd" and book["done"]:
            png = grading_overlay_plot(out / "study-gsd-grading.png", _grading_sets(study))
            lines += ["", f"![grading, target against specimens]({png.name})"]
        failed = [r for r in rows if not r["stable"]]
        if failed:
            lines += ["", "Points without a result:", ""] + [f"- {r['value']} seed {r['seed']}: {r['failed']}"
                                                           for r in failed]
        lines += ["", _trend(study, summary), "", METHOD_NOTES.get(study["name"], ""), ""]
        sections += lines

    with open(out / "points.csv", "w", newline="") as fh:
        keys = []
        for r in all_rows:
            keys += [k for k in r if k not in keys]
        w = csv.DictWriter(fh, fieldnames=keys)
        w.writeheader()
        w.writerows(all_rows)

    solver = sum(b["solver_s"] for b in bookkeeping.values())
    done = sum(b["done"] for b in bookkeeping.values())
    total = sum(b["total"] for b in bookkeeping.values())
    head = [f"# sievepack against Dang & Meguid, Section 4 ({scale} scale)", "",
            f"Built {time.strftime('%Y-%m-%d %H:%M')} on {platform.node()}. {done} of {total} points complete; "
            f"solver time summed over runs {solver / 3600:.2f} h "
            f"(runs went two at a time on 2 cores, so the wall-clock time was about half). "
            f"Paper values: {PAPER_RESULTS.name if PAPER_RESULTS.exists() else 'not found'} "
            "(only the numbers printed in the paper's text; Figures 2-10 are not given as data).", "",
            *(["**Quick scale:** every scene is shrunk (a few hundred spheres, a small box), so these numbers "
               "check the pipeline and are not comparable with the paper's.", ""] if scale == "quick" else []),
            "## Ours against the paper's printed values", "",
            "Where the paper printed a value, every quantity of that point is listed; 'n/a' marks a quantity "
            "the paper prints no value of.", "",
            "| study | quantity | value | paper | ours (mean +- std) | difference | definition |",
            "|---|---|---|---|---|---|---|"]
    for st, metric, value, ref, mean, std, diff, definition in comparison:
        shown_ref = "n/a" if ref is None else f"{ref:.4g}"
        head.append(f"| {st} | `{metric}` | {value} | {shown_ref} | {_fmt(mean, '.4g')} +- {_fmt(std, '.2g')} | "
                    f"{_fmt(diff, '+.3f') or 'n/a'} | {definition} |")
    head += ["", COMMON_NOTES, "Definitions of every column: README, Metrics. Every point and seed: "
             "[points.csv](points.csv).", ""]
    notes = out / "notes.md"  # hand-written notes on this build (how it was run), kept across rebuilds
    if notes.exists():
        sections += ["## Notes on this build", "", notes.read_text().strip(), ""]
    report = out / "report.md"
    report.write_text("\n".join(head + sections) + f"\n_Report built in {time.perf_counter() - t0:.1f} s._\n")
    if not done:
        raise SievepackError(f"{report}: written, but no study has a finished point yet; run `make paper` "
                             f"(or the study targets) first")
    return report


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

from gsd.table import load_table
from postproc.logparse import parse_log
from sievepack.errors import USER_ERRORS, SievepackError
from sievepack.runner import judge
from sievepack.scene import REPO
from sievepack.studies.study import (PAPER_RESULTS, _row, load_study, paper_values, point_name, point_record_of,
                                     read_records, record_key, study_dir, summarise, value_label, write_records)

STUDY_FILES = ["batch", "count", "height", "ratio", "gsd"]

def _trend(study: dict, summary: list[dict]) -> str:
    """One measured sentence per metric: its value at the first and the last swept value."""
    first, last = summary[0], summary[-1]
    parts = []
    for m in study["metrics"]:
        a, b = first[m + "_mean"], last[m + "_mean"]
        if a is not None and b is not None:
            parts.append(f"{m} {a:.4g} at {first['value']} and {b:.4g} at {last['value']}")
    return ("Measured: " + "; ".join(parts) + ".") if parts else ""


COMMON_NOTES = REPO / "studies" / "common-notes.md"  # causes shared by every study, measured; kept as prose


def _gather(study: dict) -> tuple[list[dict], dict, dict]:
    """Rows of every point (missing ones marked), the study's time bookkeeping, and the records of its
    finished points (from the run directories there are, else from git)."""
    out = study_dir(study)
    kept = read_records(study)
    rows, found, wall, starts, ends, ranks = [], {}, 0.0, [], [], set()
    for v in study["values"]:
        for s in study["seeds"]:
            rec = point_record_of(study, v, s, kept)
            m = rec["metrics"] if rec else {"stable": False, "failed": _why_missing(out / record_key(v, s))}
            rows.append(_row(study, v, s, m))
            if not rec:
                continue
            found[record_key(v, s)] = rec
            wall += m.get("wall_s") or 0.0
            ranks.add(rec.get("np_ranks", 1))
            if rec.get("started") and rec.get("finished"):
                starts.append(datetime.fromisoformat(rec["started"]))
                ends.append(datetime.fromisoformat(rec["finished"]))
    for r in rows:
        r["value"] = value_label(r["value"])
    span = (max(ends) - min(starts)).total_seconds() if starts else 0.0
    return rows, {"solver_s": wall, "span_s": span, "done": len(found), "total": len(rows),
                  "ranks": sorted(ranks)}, found


def _why_missing(point: Path) -> str:
    """Why a point has no result: the solver's verdict when it ran (judged again from its log), else not run."""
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


def _ours(mean, std, done: int, note: str | None = None) -> str:
    """Mean +- std over seeds, or why there is none: not run, or the reason the specimens' metrics.json gives."""
    if mean is None:
        return ("n/a: not run yet" if not done else
                f"n/a: {note}" if note else "n/a: not defined for these specimens")
    return f"{_fmt(mean, '.4g')} +- {_fmt(std, '.2g')}" if std is not None else f"{_fmt(mean, '.4g')}"


def _rdf_curves(study: dict, found: dict) -> dict:
    """g(r) per swept value, the mean over its seeds' recorded curves (they share their bins)."""
    curves = {}
    for v in study["values"]:
        gs = [found[k]["rdf_curve"] for s in study["seeds"] if (k := record_key(v, s)) in found
              and found[k].get("rdf_curve")]
        n = min((len(g["g"]) for g in gs), default=0)
        if n:
            curves[f"N = {value_label(v)} ({len(gs)} seeds)"] = (
                np.asarray(gs[0]["r_over_d"][:n]), np.mean([g["g"][:n] for g in gs], axis=0))
    return curves


def _grading_sets(study: dict, found: dict) -> dict:
    """Per soil: its sieve table and each seed's recorded grading curve."""
    soils = {}
    for v in study["values"]:
        recs = [found[k] for s in study["seeds"] if (k := record_key(v, s)) in found
                and found[k].get("grading_curve")]
        if recs:
            table = load_table(REPO / recs[0]["metrics"]["gsd"]["table"])
            soils[point_name(v)] = (table, [(np.asarray(r["grading_curve"]["d_m"]),
                                             np.asarray(r["grading_curve"]["passing_mass"])) for r in recs])
    return soils


def build_paper(scale: str = "full", out: Path | None = None) -> Path:
    """Write the combined report; returns the path of report.md."""
    from postproc.plots import grading_overlay_plot, rdf_overlay_plot, study_plot  # matplotlib, deferred

    t0 = time.perf_counter()
    out = Path(out) if out else REPO / "docs" / ("paper" if scale == "full" else "paper-quick")
    out.mkdir(parents=True, exist_ok=True)
    all_rows, sections, comparison, bookkeeping = [], [], [], {}
    for name in STUDY_FILES:
        study = load_study(REPO / "studies" / f"{name}.toml", scale)
        rows, book, found = _gather(study)
        if found != read_records(study):  # points this machine ran that git does not hold yet
            write_records(study, {**read_records(study), **found})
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
                             log_x=numeric and study["log_x"])
            lines += [f"![{metric} against {study['key']}]({png.name})", ""]
        lines += ["| value | " + " | ".join(study["metrics"]) + " | stable |",
                  "|---" * (len(study["metrics"]) + 2) + "|"]
        for r in summary:
            cells = [_ours(r[m + "_mean"], r[m + "_std"], r["stable"], r.get(m + "_note")) for m in study["metrics"]]
            lines.append(f"| {r['value']} | " + " | ".join(cells) + f" | {r['stable']}/{r['runs']} |")
            if any(r[m + "_paper"] is not None for m in study["metrics"]):
                # Where the paper printed a value, every quantity of the point is set beside it.
                for metric in study["metrics"]:
                    comparison.append((study["name"], metric, r["value"], r[metric + "_paper"], r[metric + "_mean"],
                                       r[metric + "_std"], r[metric + "_diff"],
                                       study["definitions"].get(metric, "docs/metrics.md, Metrics"), r["stable"],
                                       r.get(metric + "_note")))
        if study["overlay"] and book["done"]:
            if study["overlay"] == "rdf":
                png = rdf_overlay_plot(out / f"{study['name']}-rdf.png", _rdf_curves(study, found))
            else:
                png = grading_overlay_plot(out / f"{study['name']}-grading.png", _grading_sets(study, found))
            lines += ["", f"![{study['overlay']} over every value of {study['key']}]({png.name})"]
            lines += ["", study["overlay_note"]] if study["overlay_note"] else []
        failed = [r for r in rows if not r["stable"]]
        if failed:
            lines += ["", "Points without a result:", ""] + [f"- {r['value']} seed {r['seed']}: {r['failed']}"
                                                           for r in failed]
        lines += ["", _trend(study, summary), "", study["discussion"], ""]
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
            f"Built {time.strftime('%Y-%m-%d %H:%M')} on {platform.node()} from the study records in git "
            f"(docs/{out.name}/records/, no solver run by the build). {done} of {total} points complete; "
            f"solver time summed over their runs {solver / 3600:.2f} h. "
            f"Paper values: {PAPER_RESULTS.name if PAPER_RESULTS.exists() else 'not found'} "
            "(only the numbers printed in the paper's text; Figures 2-10 are not given as data).", "",
            "| study | points complete | solver time (h, summed over runs) | ranks per run |", "|---|---|---|---|",
            *[f"| {name} | {b['done']} of {b['total']} | {b['solver_s'] / 3600:.2f} | "
              f"{', '.join(map(str, b['ranks'])) or 'n/a: none run'} |" for name, b in bookkeeping.items()],
            "",
            f"Run with `make paper SCALE={scale} JOBS=2` (each study's points two at a time, one rank each, on 2 cores: "
            "the wall-clock time is about half the summed solver time). Every point is recorded in "
            f"docs/{out.name}/records/STUDY.json as it finishes; commit those files and the next session, on any "
            "machine, runs only the points still missing (`make study-count`, one study at a time, spreads it "
            "further). `sievepack paper` alone rebuilds this report from the records.", "",
            *(["**Quick scale:** every scene is shrunk (a few hundred spheres, a small box), so these numbers "
               "check the pipeline and are not comparable with the paper's.", ""] if scale == "quick" else []),
            "## Ours against the paper's printed values", "",
            "Where the paper printed a value, every quantity of that point is listed; 'n/a' marks a quantity "
            "the paper prints no value of.", "",
            "| study | quantity | value | paper | ours (mean +- std) | difference | definition |",
            "|---|---|---|---|---|---|---|"]
    for st, metric, value, ref, mean, std, diff, definition, runs_done, note in comparison:
        shown_ref = "n/a" if ref is None else f"{ref:.4g}"
        head.append(f"| {st} | `{metric}` | {value} | {shown_ref} | {_ours(mean, std, runs_done, note)} | "
                    f"{_fmt(diff, '+.3f') or 'n/a'} | {definition} |")
    head += ["", COMMON_NOTES.read_text().strip(), "", "Definitions of every column: docs/metrics.md, Metrics. Every point and seed: "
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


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
from sievepack.studies import records, verdicts as V
from sievepack.studies.study import (PAPER_RESULTS, _row, load_study, paper_values, point_name, point_record_of, point_scene,
                                     read_records, record_key, study_dir, summarise, value_label, write_records)

STUDY_FILES = ["batch", "count", "count-bed", "height", "height-bed", "ratio-n1000", "ratio-n2000", "ratio",
               "ratio-n10000", "ratio-n20000", "gsd"]
# The two readings of the paper's drop height: from the floor (the study) and from the bed's top at each
# release (its -bed twin); set side by side in the report.
READINGS = {"study-count": "study-count-bed", "study-height": "study-height-bed"}
READINGS_NOTES = REPO / "studies" / "drop-height-readings.md"  # which reading reproduces the paper, measured; kept as prose
READING_METRICS = ("porosity_core", "porosity_paper", "coordination_with_walls")
# The two-size mixes (Figs 5 and 10) are one study file per N; the paper's statements about them are across N.
ACROSS_N = ("study-ratio-n1000", "study-ratio-n2000", "study-ratio", "study-ratio-n10000", "study-ratio-n20000")
ACROSS_POROSITY = ("porosity_paper_landed", "porosity_core")
ACROSS_FABRIC = ("fabric_core.anisotropy_horizontal", "fabric.anisotropy_horizontal")
ACROSS_STEPS = (5000, 10000, 20000)  # "as the number of particles increase to 10 000, the changed rate ... decreased"
ACROSS_NOTES = REPO / "studies" / "ratio-across-n.md"  # what the section's numbers say, measured; kept as prose

def _prose(path: Path, before: bool = False, after: bool = False) -> list[str]:
    """A section's hand-written, measured prose (studies/*.md) as report lines, with its blank lines; none if absent."""
    if not path.exists():
        return []
    return [""] * before + [path.read_text().strip()] + [""] * after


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
    rows, found, wall, starts, ends, ranks, old = [], {}, 0.0, [], [], set(), 0
    for v in study["values"]:
        for s in study["seeds"]:
            rec = point_record_of(study, v, s, kept)
            earlier = None if rec else kept.get(record_key(v, s))
            if earlier and records.superseded(earlier, point_scene(study, v, s)):
                rec = earlier  # an earlier deck's run of the same scene: shown, marked, until rerun
                old += 1
            m = rec["metrics"] if rec else {"stable": False, "failed": _why_missing(out / record_key(v, s))}
            rows.append(_row(study, v, s, m))
            if not rec:
                continue
            rows[-1]["superseded"] = rec is earlier
            found[record_key(v, s)] = rec
            wall += m.get("wall_s") or 0.0
            ranks.add(rec.get("np_ranks", 1))
            if rec.get("started") and rec.get("finished"):
                starts.append(datetime.fromisoformat(rec["started"]))
                ends.append(datetime.fromisoformat(rec["finished"]))
    for r in rows:
        r["value"] = value_label(r["value"])
    span = (max(ends) - min(starts)).total_seconds() if starts else 0.0
    return rows, {"solver_s": wall, "span_s": span, "done": len(found) - old, "superseded": old, "total": len(rows),
                  "ranks": sorted(ranks)}, found


def _older(book: dict) -> str:
    """The points shown from an earlier deck's records (records.superseded), as a count's suffix."""
    n = book.get("superseded", 0)
    return f" (and {n}{records.SUPERSEDED_MARK} from an earlier deck)" if n else ""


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


def _trend_rows(study: dict, rows: list[dict]) -> list[tuple]:
    """The study's stated trends and RDF features, each with our measured slope or position and a verdict."""
    labels = [value_label(v) for v in study["values"]]
    xs = study["x"] or [v if isinstance(v, (int, float)) else None for v in study["values"]]
    at = dict(zip(labels, xs))
    stable = [r for r in rows if r["stable"] and at.get(r["value"]) is not None]
    reported = json.loads(PAPER_RESULTS.read_text()).get("reported_results", {}) if PAPER_RESULTS.exists() else {}
    against = study["key"] + (" (log10)" if study["log_x"] else "") + (" as small / large radius" if study["x"] else "")
    out = []
    for metric, t in study["trends"].items():
        said = reported.get(t["paper"], {}).get("trend", t["direction"])
        pts = [(at[r["value"]], r[metric]) for r in stable if r.get(metric) is not None]
        v = V.trend([p[0] for p in pts], [p[1] for p in pts], t["direction"], study["log_x"])
        slope = "n/a: " + v["why"] if v["slope"] is None else f"{v['slope']:+.3g} +- {v['interval_95']:.2g}"
        verdict = v["verdict"]
        if stable and not pts:  # run, but the metric does not apply to these specimens: say why, not "not run"
            why = next((r[metric + "_note"] for r in stable if r.get(metric + "_note")), "no reason recorded")
            slope, verdict = f"n/a: no value at the {len(stable)} stable points ({why})", "not applicable"
        out.append((study["name"], metric, against, f"{t['direction']} ({said})", slope, v["n"], verdict))
    for metric, expected in study["peaks"].items():
        v = V.peak_position([r.get(metric) for r in rows if r["stable"]], expected)
        ours = "n/a: not run yet" if v["mean"] is None else f"{v['mean']:.3f} +- {_fmt(v['std'], '.3f') or 'n/a'} (mean +- std)"
        out.append((study["name"], metric, "every value", f"a peak at {expected:g} d", ours, v["n"],
                    v["verdict"] if v["mean"] is None else f"{v['verdict']} (within 0.05 d)"))
    return out


def _readings(summaries: dict, trends: list[tuple]) -> list[str]:
    """The count and height studies under both readings of the drop height, value by value."""
    lines = ["", "## Which reading of the drop height", "",
             "The paper's drop height is read two ways: from the floor, every batch released at the same height "
             "(studies/count.toml, height.toml: the paper's scripts as we read them), or from the bed's top at each "
             "release, every batch falling the stated height (count-bed.toml, height-bed.toml). They differ where "
             "the bed is deep against the drop. Per value: mean +- seed std (seeds).", ""]
    for floor, bed in READINGS.items():
        a, b = summaries.get(floor, []), {r["value"]: r for r in summaries.get(bed, [])}
        lines += [f"| {floor} value | " + " | ".join(f"`{m}` from the floor | `{m}` from the bed" for m in READING_METRICS)
                  + " |", "|---" * (2 * len(READING_METRICS) + 1) + "|"]
        for r in a:
            o = b.get(r["value"], {})
            cells = []
            for m in READING_METRICS:
                for row in (r, o):
                    if not row.get("stable"):
                        cells.append("not run yet")
                    elif m + "_mean" not in row:
                        cells.append("n/a: not among this study's metrics")
                    elif row.get(m + "_mean") is None:  # run, but the quantity does not apply or is not kept
                        cells.append("n/a: no value at these points (the study's section says why)")
                    else:
                        cells.append(f"{row[m + '_mean']:.4g} +- {_fmt(row.get(m + '_std'), '.2g') or 'n/a'} "
                                     f"({row['stable']})")
            lines.append(f"| {r['value']} | " + " | ".join(cells) + " |")
        verdicts = {(t[0], t[1]): t[6] for t in trends}
        said = [f"`{m}` {verdicts.get((floor, m), 'n/a')} from the floor, {verdicts.get((bed, m), 'n/a')} from the bed"
                for m in READING_METRICS if (floor, m) in verdicts]
        lines += ["", f"The paper's trend ({floor}): " + "; ".join(said) + ".", ""]
    lines += _prose(READINGS_NOTES, after=True)
    return lines


def _ratio_across_n(swept: dict, draw=None) -> list[str]:
    """The ratio studies side by side over N: the paper's Fig. 5 and Fig. 10 statements, each with a verdict.

    ``swept``: study name -> (study, rows) for the studies of ACROSS_N that were built. ``draw``, given
    metric -> size ratio -> [(N, mean, std)], writes the figure and returns its path (None: no figure)."""
    per_n, shared = {}, []  # N -> {size ratio -> rows of its stable seeds}; studies run at an N another has
    for name in ACROSS_N:
        if name not in swept:
            continue
        study, rows = swept[name]
        n = point_scene(study, study["values"][0], study["seeds"][0])["particles"]["count"]
        at = dict(zip((value_label(v) for v in study["values"]), study["x"]))
        if n in per_n:
            shared.append(name)
            continue
        per_n[n] = {x: [r for r in rows if r["value"] == label and r["stable"]] for label, x in at.items()}
    if not per_n:
        return []
    if shared:  # the quick scale shrinks every ratio study to the same few hundred spheres
        return ["", "## The two-size mixes across N (Figs 5 and 10)", "",
                f"n/a: {', '.join(shared)} run at an N another ratio study has, so there is no sweep over N to judge.", ""]
    ratios = sorted({x for by in per_n.values() for x in by}, reverse=True)
    seeds = lambda n, x, m: [r[m] for r in per_n.get(n, {}).get(x, []) if r.get(m) is not None]  # noqa: E731
    metrics = ACROSS_POROSITY + ACROSS_FABRIC

    def cell(vals):
        if not vals:
            return "n/a"
        sd = f" +- {np.std(vals, ddof=1):.2g}" if len(vals) > 1 else ""
        return f"{np.mean(vals):.4g}{sd} ({len(vals)})"

    lines = ["", "## The two-size mixes across N (Figs 5 and 10)", "",
             "The paper's statements on its fifteen two-size packings are across N: \"As the number of particles "
             "increase to 10 000, the changed rate in overall porosity significantly decreased\" (Fig. 5), and "
             "\"the packing is almost isotropy when the number of particles is 20 000 for all three particle size "
             "ratios\" (Fig. 10). The five ratio study files (one per N) side by side. Per N and size ratio "
             "(small / large radius): mean +- seed std (seeds); n/a where the quantity is not defined for the "
             "specimens (each study's section says why) or the point has not run.", "",
             "| N | size ratio | " + " | ".join(f"`{m}`" for m in metrics) + " |", "|---" * (len(metrics) + 2) + "|"]
    for n in sorted(per_n):
        lines += [f"| {n} | {x:g} | " + " | ".join(cell(seeds(n, x, m)) for m in metrics) + " |" for x in ratios]
    if draw is not None:
        data = {m: {x: [(n, float(np.mean(v)), float(np.std(v, ddof=1)) if len(v) > 1 else 0.0)
                        for n in sorted(per_n) if (v := seeds(n, x, m))] for x in ratios} for m in metrics}
        png = draw(data)
        lines += ["", f"![the two-size mixes against N, per size ratio (mean +- seed std)]({png.name})"]
    a, b, c = ACROSS_STEPS
    lines += ["", f"**The porosity's change with N, per size ratio.** The change from N {a} to {b} and from {b} to "
              f"{c} (differences of the means), and the slowing: |first step| - |second step|, +- its 95 % interval "
              "(verdicts.slows). Reproduced when the interval lies above zero, opposite when below.", "",
              f"| quantity | size ratio | {a} to {b} | {b} to {c} | slowing (+- 95 %) | verdict |", "|---|---|---|---|---|---|"]
    for m in ACROSS_POROSITY:
        for x in ratios:
            v = V.slows(seeds(a, x, m), seeds(b, x, m), seeds(c, x, m))
            if v["steps"] is None:
                lines.append(f"| `{m}` | {x:g} | n/a | n/a | n/a: {v['why']} | {v['verdict']} |")
                continue
            lines.append(f"| `{m}` | {x:g} | {v['steps'][0]:+.4f} | {v['steps'][1]:+.4f} | "
                         f"{v['slowing']:+.4f} +- {v['interval_95']:.2g} | {v['verdict']} |")
    slopes = {(n, m): V.trend([x for x in ratios for _ in seeds(n, x, m)], [y for x in ratios for y in seeds(n, x, m)],
                              "rises") for n in per_n for m in ACROSS_POROSITY}
    lines += ["", "**The porosity's change with the size ratio, per N** (the other reading of the same sentence). "
              "The least-squares slope of every stable seed against the size ratio, +- 95 %; and how much smaller "
              f"it is at N {b} and {c} than at {a} (verdicts.slope_shrinks).", "",
              "| quantity | N | slope per unit of size ratio (+- 95 %) | smaller than at N " + f"{a} by (+- 95 %) | verdict |",
              "|---|---|---|---|---|"]
    for m in ACROSS_POROSITY:
        for n in sorted(per_n):
            t = slopes[(n, m)]
            slope = f"n/a: {t['why']}" if t["slope"] is None else f"{t['slope']:+.3f} +- {t['interval_95']:.2g}"
            if n in (b, c):
                k = V.slope_shrinks(slopes.get((a, m), {}), t)
                shrink = f"n/a: {k['why']}" if k["shrink"] is None else f"{k['shrink']:+.3f} +- {k['interval_95']:.2g}"
                lines.append(f"| `{m}` | {n} | {slope} | {shrink} | {k['verdict']} |")
            else:
                lines.append(f"| `{m}` | {n} | {slope} | | |")
    lines += ["", "**The fabric against N, per size ratio** (Fig. 10: more isotropic with more particles). The "
              "slope of the horizontal anisotropy against log10 N over every N that has it, +- 95 %, direction falls.", "",
              "| quantity | size ratio | N with a value | slope per decade of N (+- 95 %) | verdict |", "|---|---|---|---|---|"]
    for m in ACROSS_FABRIC:
        for x in ratios:
            ns = [n for n in sorted(per_n) if seeds(n, x, m)]
            t = V.trend([n for n in ns for _ in seeds(n, x, m)], [y for n in ns for y in seeds(n, x, m)], "falls",
                        log_x=True)
            slope = f"n/a: {t['why']}" if t["slope"] is None else f"{t['slope']:+.4f} +- {t['interval_95']:.2g}"
            lines.append(f"| `{m}` | {x:g} | {', '.join(map(str, ns)) or 'none'} | {slope} | {t['verdict']} |")
    lines += _prose(ACROSS_NOTES, before=True)
    return lines + [""]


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
    from postproc.plots import across_n_plot, grading_overlay_plot, rdf_overlay_plot, study_plot  # matplotlib, deferred

    t0 = time.perf_counter()
    out = Path(out) if out else REPO / "docs" / ("paper" if scale == "full" else "paper-quick")
    out.mkdir(parents=True, exist_ok=True)
    all_rows, sections, comparison, trends, bookkeeping, summaries = [], [], [], [], {}, {}
    runs = {}  # (deck digest, resolved scene) -> solver time: a run shared by studies counts once in the total
    swept = {}  # study name -> (study, rows), for the sections that set studies side by side
    for name in STUDY_FILES:
        study = load_study(REPO / "studies" / f"{name}.toml", scale)
        rows, book, found = _gather(study)
        swept[study["name"]] = (study, rows)
        committed = read_records(study)
        if any(committed.get(k) != r for k, r in found.items()):  # points this machine ran that git does not hold yet
            write_records(study, {**committed, **found})
        bookkeeping[study["name"]] = book
        runs.update({(r["deck_sha256"], r["scene"]): r["metrics"].get("wall_s") or 0.0 for r in found.values()})
        summary = summarise(study, rows)
        summaries[study["name"]] = summary
        paper = paper_values(study)
        for r in rows:
            all_rows.append({"study": study["name"], **r})
        lines = [f"## {study['name']}: {study['key']}", "",
                 f"{book['done']} of {book['total']} points complete{_older(book)} ({len(study['seeds'])} seeds per value); "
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
                    seeds = [p[metric] for p in rows if p["value"] == r["value"] and p["stable"] and p[metric] is not None]
                    comparison.append((study["name"], metric, r["value"], r[metric + "_paper"], seeds,
                                       study["definitions"].get(metric, "docs/metrics.md, Metrics"), r["stable"],
                                       r.get(metric + "_note")))
        trends += _trend_rows(study, rows)
        if study["overlay"] and (book["done"] or book["superseded"]):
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

    solver = sum(runs.values())
    done = sum(b["done"] for b in bookkeeping.values())
    older = {"superseded": sum(b["superseded"] for b in bookkeeping.values())}
    total = sum(b["total"] for b in bookkeeping.values())
    head = [f"# sievepack against Dang & Meguid, Section 4 ({scale} scale)", "",
            f"Built {time.strftime('%Y-%m-%d %H:%M')} on {platform.node()} from the study records in git "
            f"(docs/{out.name}/records/, no solver run by the build). {done} of {total} points complete{_older(older)}; "
            f"solver time summed over their {len(runs)} distinct runs {solver / 3600:.2f} h (a run two studies share, "
            "such as the batch study's 2 % points that are the count study's N = 5000, counts once; the table "
            "below counts it in each). "
            f"Paper values: {PAPER_RESULTS.name if PAPER_RESULTS.exists() else 'not found'} "
            "(only the numbers printed in the paper's text; Figures 2-10 are not given as data).", "",
            "| study | points complete | solver time (h, summed over runs) | ranks per run |", "|---|---|---|---|",
            *[f"| {name} | {b['done']} of {b['total']}{_older(b)} | {b['solver_s'] / 3600:.2f} | "
              f"{', '.join(map(str, b['ranks'])) or 'n/a: none run'} |" for name, b in bookkeeping.items()],
            "", *([records.SUPERSEDED_NOTE + " Their values are in every table and verdict below, as their "
                   "study's count says.", ""] if older["superseded"] else []),
            f"Run with `make paper SCALE={scale} JOBS=2` (each study's points two at a time, one rank each, on 2 cores: "
            "the wall-clock time is about half the summed solver time). Every point is recorded in "
            f"docs/{out.name}/records/STUDY.json as it finishes; commit those files and the next session, on any "
            "machine, runs only the points still missing (`make study-count`, one study at a time, spreads it "
            "further). `sievepack paper` alone rebuilds this report from the records.", "",
            *(["**Quick scale:** every scene is shrunk (a few hundred spheres, a small box), so these numbers "
               "check the pipeline and are not comparable with the paper's.", ""] if scale == "quick" else []),
            "## Ours against the paper's printed values", "",
            "Where the paper printed a value, every quantity of that point is listed; 'n/a' marks a quantity "
            "the paper prints no value of. Ours: the mean over seeds +- the 95 % interval of that mean "
            "(t(0.975, n - 1) s / sqrt(n)); the seed standard deviation s beside it. **Within the seed spread**: "
            f"the paper's value lies within {V.SPREAD_WIDTH:g} s of our mean, where one more seed of ours could fall "
            "(sievepack/studies/verdicts.py).", "",
            "| study | quantity | value | paper | ours (mean +- 95 %) | seed std | difference | within the seed spread | definition |",
            "|---|---|---|---|---|---|---|---|---|"]
    for st, metric, value, ref, seeds, definition, runs_done, note in comparison:
        shown_ref = "n/a" if ref is None else f"{ref:.4g}"
        if ref is None or not seeds:
            ours = _ours(None if not seeds else float(np.mean(seeds)), None, runs_done, note)
            head.append(f"| {st} | `{metric}` | {value} | {shown_ref} | {ours} | | n/a | n/a | {definition} |")
            continue
        v = V.printed_value(seeds, ref)
        within = "n/a: one seed" if v["within_spread"] is None else ("yes" if v["within_spread"] else "no")
        head.append(f"| {st} | `{metric}` | {value} | {shown_ref} | {v['mean']:.4g} +- {_fmt(v['interval_95'], '.2g') or 'n/a'} "
                    f"({v['n']} seed{'s' if v['n'] != 1 else ''}) | {_fmt(v['std'], '.2g') or 'n/a'} | {v['difference']:+.3f} | {within} | {definition} |")
    head += ["", "## The trends the paper states", "",
             "The paper's Figures 2-10 are not given as numbers; their text states directions. Ours: the "
             "least-squares slope through every stable seed's point (per decade of the swept value where the study "
             "plots it on a log axis), +- its 95 % interval. Reproduced when the interval lies wholly on the paper's "
             "side of zero; opposite when wholly on the other side; not resolved when it straddles zero; not "
             "applicable when the points ran but the quantity does not exist for their specimens (the reason is "
             "given); not measured when too few points have run.", "",
             "| study | quantity | against | the paper | our slope (+- 95 %) | points | verdict |",
             "|---|---|---|---|---|---|---|"]
    head += [f"| {t[0]} | `{t[1]}` | {t[2]} | {t[3]} | {t[4]} | {t[5]} | {t[6]} |" for t in trends]
    head += _readings(summaries, trends)
    head += _ratio_across_n(swept, lambda data: across_n_plot(out / "ratio-across-n.png", data))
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


"""`make study-accuracy`: what each knob costs in fidelity and saves in time, on two real specimens.

studies/accuracy.toml names the specimens, the points (a reference, a default, and one knob changed
from the default per point) and the bulk metrics. For each point and seed the run's metrics.json
gives wall time, steps and the metrics; per point the mean over seeds, the seed spread (half the
range) and the error (distance of the mean from the specimen's reference mean). Results:
docs/accuracy.md, docs/accuracy.csv, one Pareto plot per specimen. Finished runs are reused, so a
study cut short is finished by running it again; `--report` writes the documents from what is there.
"""
from __future__ import annotations

import argparse
import csv
import json
import math
import os
import platform
import sys
import time
from concurrent.futures import ThreadPoolExecutor, as_completed
from pathlib import Path

import numpy as np
from tqdm import tqdm

from sievepack.errors import USER_ERRORS, SievepackError
from sievepack.scene import REPO, load_scene, preset_overrides, read_toml
from sievepack.restart import run_or_reuse
from sievepack.studies.records import (SUPERSEDED_MARK, SUPERSEDED_NOTE, find_metrics, new_record, quoted_time,
                                       read as read_record_file, still_valid, superseded, write as write_record_file)
from sievepack.studies.study import metric_note, metric_value

STUDY = REPO / "studies" / "accuracy.toml"
LABELS = {"porosity_bulk": "core porosity", "voronoi.porosity_cells": "Voronoi porosity",
          "order.solid_fraction_core": "solid-like fraction", "coordination_mean": "coordination",
          "grading_max_deviation_pp": "grading error (pp)", "porosity_paper": "porosity (Eq. 15)",
          "porosity_bulk_uncertainty": "core porosity 95 % half-width (one run)"}


def load(path: Path = STUDY, scale: str = "full") -> dict:
    """The study as data: specimens (scene, overrides), points in run order, seeds, metrics, presets."""
    if scale not in ("full", "quick"):
        raise SievepackError(f"--scale must be full or quick, got {scale!r}")
    raw = read_toml(path, "study")
    st, quick = raw.get("study", {}), raw.get("quick", {}) if scale == "quick" else {}
    specimens = {}
    for name, sp in raw.get("specimens", {}).items():
        scene = str((path.parent / sp["scene"]).resolve()) if sp.get("scene") else None
        extra = quick.get("specimens", {}).get(name, {}).get("set", [])
        specimens[name] = {"scene": scene, "title": sp.get("title", name), "set": list(sp.get("set", [])) + list(extra),
                           "seeds": sp.get("seeds")}
    points = []
    for i, p in enumerate(raw.get("points", [])):
        for key in ("specimen", "name", "knob"):
            if key not in p:
                raise SievepackError(f"{path}: points[{i}] needs {key}")
        if p["specimen"] not in specimens:
            raise SievepackError(f"{path}: points[{i}].specimen = {p['specimen']!r} is not a [specimens] table")
        quick_sets = quick.get("points", {})
        overrides = list(quick_sets.get(f"{p['specimen']}/{p['name']}", quick_sets.get(p["name"], p.get("set", []))))
        # a point's seeds: its own, else its specimen's, else the study's (quick: the quick seeds for all)
        seeds = quick.get("seeds") or p.get("seeds") or specimens[p["specimen"]]["seeds"] or st.get("seeds", [1, 2, 3])
        points.append({"specimen": p["specimen"], "name": p["name"], "knob": p["knob"], "set": overrides,
                       "reference": p.get("reference", "reference"), "baseline": p.get("baseline", "default"),
                       "seeds": list(seeds)})
    for sp in specimens:
        names = [p["name"] for p in points if p["specimen"] == sp]
        # every point's reference and baseline a point of its specimen (a specimen that measures one trade, the
        # narrow sand, names its own)
        for p in (p for p in points if p["specimen"] == sp):
            for key in ("reference", "baseline"):
                if p[key] not in names:
                    raise SievepackError(f"{path}: point {sp}/{p['name']}: {key} = {p[key]!r} is not a point of {sp!r}")
    presets = {k: v["point"] for k, v in raw.get("presets", {}).items()}
    for name, point in presets.items():  # a preset is measured by a point that sets exactly its overrides
        for p in (p for p in points if p["name"] == point):
            if sorted(p["set"]) != sorted(preset_overrides(name)):
                raise SievepackError(f"{path}: point {p['specimen']}/{point} measures preset {name} but sets "
                                     f"{p['set']}, not the preset's {preset_overrides(name)}")
    return {"name": st.get("name", "accuracy"), "scale": scale, "seeds": list(quick.get("seeds", st.get("seeds", [1, 2, 3]))),
            "metrics": list(st["metrics"]), "shown": list(st.get("shown", [])), "specimens": specimens,
            "points": points, "presets": presets}


def seeds_of(study: dict, point: dict) -> list[int]:
    """The seeds a point runs: its own where it names them, else the study's."""
    return list(point.get("seeds") or study["seeds"])


def run_dir(study: dict, point: dict, seed: int) -> Path:
    return REPO / "runs" / (study["name"] + ("-quick" if study["scale"] == "quick" else "")) / point["specimen"] / \
        f"{point['name']}-s{seed}"


def _metrics_if_done(out: Path) -> dict | None:
    f = out / "metrics.json"
    return json.loads(f.read_text()) if f.exists() else None


def _row(study: dict, point: dict, seed: int, m: dict) -> dict:
    failed = str(m.get("failed", "")).replace(str(REPO) + os.sep, "")  # no machine's paths in the documents
    row = {"specimen": point["specimen"], "point": point["name"], "knob": point["knob"], "seed": seed,
           "stable": bool(m.get("stable")), "failed": failed, "wall_s": m.get("wall_s"), "steps": m.get("steps"),
           "n_particles": m.get("n_particles"), **quoted_time(m)}
    for key in study["metrics"] + study["shown"]:
        v = metric_value(m, key)
        row[key] = float(v) if isinstance(v, (int, float)) and math.isfinite(v) else None
    # a null metric keeps the reason metrics.json gives, so the report can say why it is n/a
    row["notes"] = {k: n for k in study["metrics"] + study["shown"] if row[k] is None and (n := metric_note(m, k))}
    return row


def _overrides(study: dict, point: dict, seed: int) -> list[str]:
    return study["specimens"][point["specimen"]]["set"] + point["set"] + [f"insertion.seed={seed}"]


# The study's runs outlive their directories (runs/ is not committed): each finished run leaves a
# record (sievepack/studies/records.py) with its row, so a fresh clone reuses it.
def records_path(study: dict) -> Path:
    name = study["name"]
    return REPO / "docs" / (f"{name}-runs.json" if study["scale"] == "full" else f"{name}-quick/{name}-runs.json")


def read_records(study: dict) -> dict:
    return read_record_file(records_path(study))


def record_key(point: dict, seed: int) -> str:
    return f"{point['specimen']}/{point['name']}-s{seed}"


def _scene(study: dict, point: dict, seed: int):
    return load_scene(study["specimens"][point["specimen"]]["scene"], _overrides(study, point, seed))


def _still_valid(study: dict, point: dict, seed: int, rec: dict | None) -> bool:
    """A record stands for the run the study would make now (records.still_valid)."""
    return bool(rec) and still_valid(rec, _scene(study, point, seed))


def run_point(study: dict, point: dict, seed: int, records: dict) -> tuple[dict, dict | None]:
    """The point's row and its record: from its run directory, else from a valid record, else run now."""
    out = run_dir(study, point, seed)
    rec = records.get(record_key(point, seed))
    if _metrics_if_done(out) is None and _still_valid(study, point, seed, rec):
        return rec["row"], rec
    if _metrics_if_done(out) is None and (other := _from_other_study(study, point, seed)):
        return other["row"], other
    spec = study["specimens"][point["specimen"]]
    m = run_or_reuse(spec["scene"], _overrides(study, point, seed), out, 1, reuse=_metrics_if_done)
    row = _row(study, point, seed, m)
    return row, new_record(out, row=row)


def collect(study: dict, records: dict) -> tuple[list[dict], dict]:
    """Rows of the runs already finished, from their directories or records, and every record to keep;
    nothing run. A record made by an earlier deck of the same scene (records.superseded) is kept and its
    row shown with ``superseded`` (its date) until the point is rerun; no record read is dropped."""
    rows, kept = [], dict(records)
    for p in study["points"]:
        for s in seeds_of(study, p):
            key = record_key(p, s)
            out, rec = run_dir(study, p, s), records.get(key)
            m = _metrics_if_done(out)
            if m is not None:
                rows.append(_row(study, p, s, m))
                if (made := new_record(out, row=rows[-1])):
                    kept[key] = made
            elif _still_valid(study, p, s, rec):
                rows.append(rec["row"])
            elif (other := _from_other_study(study, p, s)):
                rows.append(other["row"])
                kept[key] = other
            elif rec and superseded(rec, _scene(study, p, s)):
                rows.append({**rec["row"], "superseded": rec.get("recorded") or "unknown"})
    return rows, kept


def _from_other_study(study: dict, point: dict, seed: int) -> dict | None:
    """This point's row and record from another study's run of the same scene and deck (records.find_metrics)."""
    other = find_metrics(_scene(study, point, seed), exclude=records_path(study))
    if not other:
        return None
    row = _row(study, point, seed, other["metrics"])
    return {"row": row, "scene": other["scene"], "deck_sha256": other["deck_sha256"], "recorded": other.get("recorded"),
            "from": "another study's run of the same scene and deck"}


def write_records(study: dict, kept: dict) -> Path:
    return write_record_file(records_path(study), kept)


def point_engine(study: dict, point: dict) -> str:
    """The engine a point runs on: its specimen's scene with its overrides, resolved."""
    return load_scene(study["specimens"][point["specimen"]]["scene"], _overrides(study, point, 1))["engine"]["name"]


def summarise(study: dict, rows: list[dict]) -> list[dict]:
    """Per point: means over its seeds, the seed spread, and the error against its specimen's reference."""
    keys = study["metrics"] + study["shown"]

    def stats(pts, k):
        xs = [r[k] for r in pts if r.get(k) is not None and not r.get("failed")]
        if not xs:
            return None, None
        return float(np.mean(xs)), (float((max(xs) - min(xs)) / 2) if len(xs) > 1 else None)

    out = []
    for p in study["points"]:
        pts = [r for r in rows if r["specimen"] == p["specimen"] and r["point"] == p["name"]]
        ref = [r for r in rows if r["specimen"] == p["specimen"] and r["point"] == p["reference"]]
        row = {"specimen": p["specimen"], "point": p["name"], "knob": p["knob"], "set": " ".join(p["set"]),
               "engine": point_engine(study, p), "reference": p["reference"], "baseline": p["baseline"],
               "seeds_done": sum(1 for r in pts if not r.get("failed")), "seeds_planned": len(seeds_of(study, p)),
               "superseded": sum(1 for r in pts if r.get("superseded")),
               "stable": bool(pts) and all(r["stable"] for r in pts),
               "failed": "; ".join(sorted({r["failed"] for r in pts if r.get("failed")}))}
        for k in ("wall_s", "steps", "n_particles"):
            row[k] = stats(pts, k)[0]
        notes = {}
        for r in pts:  # older records carry no notes: any seed's reason stands for the point's
            for k, n in (r.get("notes") or {}).items():
                notes.setdefault(k, n)
        ref_wall = stats(ref, "wall_s")[0]
        row["time_vs_reference"] = row["wall_s"] / ref_wall if row["wall_s"] and ref_wall else None
        for k in keys:
            mean, spread = stats(pts, k)
            ref_mean = stats(ref, k)[0]
            row[k], row[k + "_spread"] = mean, spread
            xs = [r[k] for r in pts if r.get(k) is not None and not r.get("failed")]
            row[k + "_std"], row[k + "_n"] = (float(np.std(xs, ddof=1)) if len(xs) > 1 else None), len(xs)
            row[k + "_mean_95"] = mean_interval(row[k + "_std"], len(xs))
            row[k + "_error"] = abs(mean - ref_mean) if mean is not None and ref_mean is not None else None
        row["not_applicable"] = {k: notes.get(k, "no reason recorded") for k in keys
                                 if row[k] is None and row["seeds_done"]}
        out.append(row)
    return out


def _fmt(x, spec=".3f"):
    return "-" if x is None else format(x, spec)


def _cell(r: dict, k: str) -> str:
    if r[k] is None:
        return "n/a"
    digits = ".1f" if k.endswith("_pp") else ".2f" if k == "coordination_mean" else ".3f"
    spread = f" +- {_fmt(r[k + '_spread'], digits)}" if r[k + "_spread"] is not None else ""
    err = "" if r["point"] == r["reference"] else f" ({_fmt(r[k + '_error'], digits)})"
    return f"{_fmt(r[k], digits)}{spread}{err}"


# The trades a scene can make, each as (specimen, the point that undoes it, the point that makes it): the
# point that makes it is the undoing point's baseline unless named. One entry per engine, the default
# engine's first; a report quotes the entry of the scene's own engine. The engine's own trade: a LIGGGHTS
# run damps no moments, and the default, LAMMPS, damps them as the paper does.
TRADE_POINTS = {
    "gsd.scale": [("demo", "scale10", None), ("graded", "fast-scale10", None), ("graded", "scale10", None)],
    "gsd.scale x5": [("demo", "scale5", None), ("graded", "scale5", None)],
    "gsd.scale x1": [("demo", "scale1", None)],  # the real sizes
    "stiffness": [("demo", "E4.5e8", None), ("graded", "fast-E4.5e8", None), ("graded", "E4.5e8", None)],
    # walls where a graded core resolves them (the narrow sand's 8 d_max box), then the demo's, then the mono base's
    "sides": [("narrow", "dt0.2", "periodic"), ("demo", "walls", None), ("base", "default", "lammps-periodic")],
    # the narrow period the demo's cell trades (2.1 d_max), undone by one twice as wide
    "cell width": [("demo", "width0.4", "dt0.2")],
    # whether 4.1 d_max is wide enough: the 4.1 d_max cell against one 6.2 d_max wide
    "cell width 6.2": [("demo", "width0.6", "width0.4")],
    "time step": [("demo", "default", "dt0.2"), ("graded", "default", "dt0.2"), ("graded", "liggghts", "liggghts-dt0.2")],
    "release": [("base", "default", "above-bed")],
    "engine": [("demo", "dt0.2", "liggghts-dt0.2"), ("graded", "default", "liggghts")],
    # a knob a scene turns away from the paper's: the point that turns it makes the trade, its baseline undoes it
    "size classes": [("demo", "dt0.2", "K4"), ("graded", "liggghts", "K4")],
    "S_c threshold": [("demo", "dt0.2", "sc0.05"), ("base", "default", "lammps-sc0.05"), ("base", "liggghts", "sc0.05")],
    "damping": [("demo", "dt0.2", "damping0.1"), ("base", "default", "lammps-damping0.1"),
                ("base", "liggghts", "damping0.1")],
}


TRADE_SEEDS = 3  # seeds a trade needs to be quoted from its first specimen (fewer: an entry with more is)


def mean_interval(s, n: int) -> float | None:
    """95 % half-width of a mean over n seeds of standard deviation s (Student t, n - 1 degrees of freedom):
    how well a point's mean is resolved; None under two seeds."""
    from scipy.stats import t as student_t  # deferred: scipy.stats is slow to import

    if s is None or n < 2:
        return None
    return float(student_t.ppf(0.975, n - 1) * s / math.sqrt(n))


def pooled_resolution(spreads: list[tuple[float, int]], n: int) -> dict | None:
    """The seed scatter a specimen's points share: from each point's (seed standard deviation, seeds), the
    pooled standard deviation, the 95 % half-width it gives a mean over ``n`` seeds (Student t on the pooled
    degrees of freedom), and Bartlett's p-value for the points' variances being equal (small: they differ,
    and each point's own half-width stands instead). None under two points of 2 or more seeds."""
    from scipy.stats import chi2, t as student_t  # deferred: scipy.stats is slow to import

    groups = [(s, k) for s, k in spreads if s is not None and k >= 2]
    if len(groups) < 2:
        return None
    df = sum(k - 1 for _, k in groups)
    pooled = math.sqrt(sum((k - 1) * s ** 2 for s, k in groups) / df)
    bartlett_p = None
    if pooled > 0 and all(s > 0 for s, _ in groups):  # Bartlett's statistic from the variances alone
        m = len(groups)
        stat = (df * math.log(pooled ** 2) - sum((k - 1) * math.log(s ** 2) for s, k in groups)) / (
            1 + (sum(1 / (k - 1) for _, k in groups) - 1 / df) / (3 * (m - 1)))
        bartlett_p = float(chi2.sf(stat, m - 1))
    return {"std": pooled, "df": df, "points": len(groups), "n": n,
            "half_width": float(student_t.ppf(0.975, df) * pooled / math.sqrt(n)), "bartlett_p": bartlett_p}


def difference_interval(s_a, n_a: int, s_b, n_b: int) -> float | None:
    """95 % half-width of a difference of two means over seeds (Welch: unequal variances), or None
    under two seeds on either side."""
    from scipy.stats import t as student_t  # deferred: scipy.stats is slow to import

    if s_a is None or s_b is None or n_a < 2 or n_b < 2:
        return None
    va, vb = s_a ** 2 / n_a, s_b ** 2 / n_b
    if va + vb == 0:
        return 0.0
    df = (va + vb) ** 2 / (va ** 2 / (n_a - 1) + vb ** 2 / (n_b - 1))
    return float(student_t.ppf(0.975, df) * math.sqrt(va + vb))


def trade_effects(summary: list[dict]) -> dict:
    """For each trade a scene can make and each engine it was measured on, what undoing it changes: the
    mean of the point that makes it minus the undoing point's (per bulk metric, with both seed spreads and
    the 95 % interval of the difference), and the one's wall time over the other's."""
    rows = {(r["specimen"], r["point"]): r for r in summary}
    out = {}
    for trade, entries in TRADE_POINTS.items():
        found: dict[str, list[dict]] = {}  # engine -> the effect of each of its entries measured, in order
        for specimen, point, made_by in entries:
            r = rows.get((specimen, point))
            made = rows.get((specimen, made_by or (r or {}).get("baseline", "default")))
            if not made or not r or not r["seeds_done"] or not made["seeds_done"]:
                continue
            effect = {"point": point, "against": made["point"], "specimen": specimen, "set": r["set"],
                      "trading_set": made["set"],
                      "engine": r["engine"], "seeds": min(r["seeds_done"], made["seeds_done"]),
                      # runs of either point made by an earlier deck of the scene (records.superseded)
                      "superseded_runs": r.get("superseded", 0) + made.get("superseded", 0),
                      "time_ratio": made["wall_s"] / r["wall_s"] if r["wall_s"] else None,
                      # the same ratio in sphere-steps: what the wall times measure, free of the load the
                      # machine was under when each run was recorded
                      "work_ratio": (made["steps"] * made["n_particles"] / (r["steps"] * r["n_particles"])
                                     if r.get("steps") and r.get("n_particles") and made.get("steps") else None)}
            for k in ("porosity_bulk", "order.solid_fraction_core", "coordination_mean"):
                if made[k] is not None and r[k] is not None:
                    effect[k] = {"difference": made[k] - r[k], "spread_default": made[k + "_spread"],
                                 "spread_point": r[k + "_spread"],
                                 "interval_95": difference_interval(made.get(k + "_std"), made.get(k + "_n", 0),
                                                                    r.get(k + "_std"), r.get(k + "_n", 0))}
            found.setdefault(r["engine"], []).append(effect)
        for engine, effects in found.items():
            # the first entry with the study's 3 seeds stands; until one has them, the (first) one with the most;
            # the others measured on that engine are quoted beside it, briefly: another specimen may differ
            chosen = next((e for e in effects if e["seeds"] >= TRADE_SEEDS), None) or max(effects, key=lambda e: e["seeds"])
            others = [{**{k: e[k] for k in ("specimen", "point", "against", "seeds")},
                       "porosity_bulk": e.get("porosity_bulk")} for e in effects if e is not chosen]
            out.setdefault(trade, {})[engine] = {**chosen, **({"also": others} if others else {})}
    return out


def trade_commands(study: dict, effects: dict) -> dict:
    """For each trade and engine with no effect measured (or one of fewer than TRADE_SEEDS seeds), the
    command that runs the points of its first entry on that engine; a report names it."""
    names = {(p["specimen"], p["name"]): p for p in study["points"]}
    out = {}
    for trade, entries in TRADE_POINTS.items():
        for specimen, point, made_by in entries:
            undo = names.get((specimen, point))
            if undo is None:
                continue
            made = names.get((specimen, made_by or undo["baseline"]))
            engine = point_engine(study, undo)
            held = effects.get(trade, {}).get(engine)
            if engine in out.get(trade, {}) or (held and held["seeds"] >= TRADE_SEEDS):
                continue
            points = " ".join(f"--point {specimen}/{q['name']}" for q in (undo, made) if q)
            out.setdefault(trade, {})[engine] = f"python -m sievepack.studies.accuracy {points}"
    return out


def _resolution(rows: list[dict], seeds: int) -> list[str]:
    """How well a specimen's points resolve their mean core porosity: each point's own 95 % half-width, and
    the one the seed scatter pooled over the points of the specimen's full seeds gives, where their variances
    do not differ."""
    own = [f"{r['point']} {r['porosity_bulk_mean_95']:.4f} ({r['porosity_bulk_n']})" for r in rows
           if r.get("porosity_bulk_mean_95") is not None]
    if not own:
        return []
    lines = ["", "How well each point's mean core porosity is resolved: the 95 % half-width of the mean over its "
             "seeds, t(0.975, n - 1) s / sqrt(n), with s the seed standard deviation (n seeds in brackets): "
             + ", ".join(own) + "."]
    full = [r for r in rows if r.get("porosity_bulk_n", 0) >= seeds and r.get("porosity_bulk_std") is not None]
    pooled = pooled_resolution([(r["porosity_bulk_std"], r["porosity_bulk_n"]) for r in full], seeds)
    if pooled:
        same = pooled["bartlett_p"] is not None and pooled["bartlett_p"] >= 0.05
        lines[-1] += (f" Pooled over the {pooled['points']} points of {seeds} seeds ({', '.join(r['point'] for r in full)}),"
                      f" the seed standard deviation is {pooled['std']:.4f} ({pooled['df']} degrees of freedom), which "
                      f"resolves a mean over {seeds} seeds to +- {pooled['half_width']:.4f} (95 %); Bartlett's test of "
                      "their variances being equal gives p "
                      + (f"{pooled['bartlett_p']:.2f}" if pooled["bartlett_p"] is not None else "n/a (a zero variance)")
                      + (": no sign they differ, so the pooled value is the better estimate of each point's"
                         if same else ": they differ, so each point's own half-width stands") + ".")
    return lines


def _trades_section(effects: dict) -> list[str]:
    """The trades table: what a run's report quotes under "What this scene trades", per engine."""
    lines = ["## The trades a scene makes", "",
             "Each trade against the point that undoes it, on the engine it was measured on: the trading point's "
             "mean minus the undoing point's, with the 95 % interval of the difference (Welch, over the seeds of "
             "both) and the larger of the two seed spreads; cost as the undoing point's over the trading point's "
             "(x in sphere-steps, the wall-time ratio as recorded beside it). A run's report quotes only its own "
             "engine's row (docs/accuracy-trades.json). Not listed: not measured on that engine yet "
             "(`make study-accuracy` runs it).", "",
             "| trade | engine | trading point | undoing point | seeds | core porosity | coordination | solid-like "
             "fraction | cost of undoing it (sphere-steps; wall) |", "|---|---|---|---|---|---|---|---|---|"]

    def cell(e, digits):
        if not e:
            return "n/a: no bulk value at these points"
        interval = f" +- {e['interval_95']:.{digits}f}" if e.get("interval_95") is not None else ""
        spreads = [x for x in (e["spread_default"], e["spread_point"]) if x is not None]
        return f"{e['difference']:+.{digits}f}{interval} (spread {max(spreads):.{digits}f})" if spreads else \
            f"{e['difference']:+.{digits}f}{interval}"

    for trade, by_engine in effects.items():
        for engine, e in by_engine.items():
            work = f"{1 / e['work_ratio']:.2f}x" if e.get("work_ratio") else "-"
            wall = f"{1 / e['time_ratio']:.2f}x" if e.get("time_ratio") else "-"
            mark = SUPERSEDED_MARK if e.get("superseded_runs") else ""
            lines.append(f"| {trade} | {engine} | {e['specimen']}/{e['against']} | {e['point']}{mark} | {e['seeds']} | "
                         f"{cell(e.get('porosity_bulk'), 3)} | {cell(e.get('coordination_mean'), 2)} | "
                         f"{cell(e.get('order.solid_fraction_core'), 3)} | {work}; {wall} |")
    if any(e.get("superseded_runs") for by_engine in effects.values() for e in by_engine.values()):
        lines += ["", SUPERSEDED_NOTE]
    return lines + [""]


def write_report(study: dict, summary: list[dict], docs: Path, study_s: float | None, jobs: int = 1,
                 records: dict | None = None) -> list[Path]:
    docs.mkdir(parents=True, exist_ok=True)
    effects = trade_effects(summary)
    (docs / "accuracy-trades.json").write_text(json.dumps(
        {"source": "docs/accuracy.md (make study-accuracy)",
         "specimens": {k: v["title"] for k, v in study["specimens"].items()},
         "scale": study["scale"], "trades": effects,
         # per trade and engine not yet measured on 3 seeds: what runs it (a run's report names it)
         "commands": trade_commands(study, effects)}, indent=2))
    with open(docs / "accuracy.csv", "w", newline="") as fh:
        w = csv.DictWriter(fh, fieldnames=list(summary[0].keys()))
        w.writeheader()
        w.writerows({**r, "not_applicable": json.dumps(r["not_applicable"])} for r in summary)
    plots = _pareto_plots(study, summary, docs)
    keys = study["metrics"] + study["shown"]
    done = sum(r["seeds_done"] for r in summary)
    planned = sum(r["seeds_planned"] for r in summary)
    core_s = sum((r["wall_s"] or 0) * r["seeds_done"] for r in summary)
    lines = ["# What accuracy costs in time", "",
             f"Measured {time.strftime('%Y-%m-%d')} on {platform.node()} ({os.cpu_count()} cores, {platform.machine()}; "
             "each point's engine in its table: LAMMPS from PyPI, the default, or LIGGGHTS 3.8 from Debian), each run on 1 rank, "
             f"{'one' if jobs == 1 else jobs} at a time. Wall times are as each run recorded them, on a shared machine "
             "whose speed varied by up to 1.5x between sessions, and some runs shared it with others (the interval "
             "study's seeds, reused here, ran two at a time): compare cost between points by their steps and spheres "
             "(docs/accuracy-trades.json gives each trade's ratio of sphere-steps beside its ratio of wall times).", "",
             f"`make study-accuracy{' SCALE=quick' if study['scale'] == 'quick' else ''}` (sievepack/studies/accuracy.py, "
             f"points in studies/accuracy.toml). {done} of {planned} runs done; their solver time adds up to "
             f"{core_s / 60:.0f} core-minutes" + (f", this invocation took {study_s / 60:.1f} min" if study_s else "")
             + ". A point not yet run says so; running the study again runs only what is missing.", "",
             _records_line(study, records or {}), "",
             "**How to read it.** Each specimen has a *reference* (time step half the default, S_c threshold "
             "stricter, 0.001 on the mono bed, 0.003 on the graded one, whose bouncing fines keep S_c above 0.002: "
             "the numerically converged specimen) and a *default* (the scene as a user runs "
             "it), on the default engine, LAMMPS, and the same pair on LIGGGHTS (`reference-liggghts`, `liggghts`). "
             "Every other point changes one knob from its baseline and is measured against its engine's reference. "
             "On the default engine the knobs are measured on the demo's cell (the graded accuracy specimen: its "
             "core is deep enough for a bulk value) and on the mono base scene; the 7000-sphere graded cell's "
             "knob rows are LIGGGHTS', measured when it was the default engine (until 2026-12), against their "
             "own LIGGGHTS baseline. A cell is the mean over the point's "
             "seeds (runs: done of planned), +- the seed spread (half the range), and in brackets the error: "
             "the distance of the mean from the reference's mean. An error no larger than the spreads is noise. "
             "Errors are taken on bulk measures: core porosity (`porosity_bulk`, the core box 2 d_max clear of "
             "floor, walls and surface), volume-weighted Voronoi porosity of the core spheres "
             "(`voronoi.porosity_cells`), the solid-like fraction of core spheres (`order.solid_fraction_core`, "
             "q6 bond order), coordination (`coordination_mean`) and the worst error in percent passing at the "
             "table's sieves (`grading_max_deviation_pp`, graded specimen). Eq. 15 porosity is shown for the paper, "
             "not used as an accuracy measure (it depends on how the surface is defined). docs/metrics.md, Metrics, has "
             "every definition.", ""]
    for sp, spec in study["specimens"].items():
        rows = [r for r in summary if r["specimen"] == sp]
        lines += [f"## {sp}: {spec['title']}", "",
                  "| point | engine | knob | overrides | runs | wall (s) | x reference | steps | "
                  + " | ".join(LABELS.get(k, k) for k in keys) + " | stable |",
                  "|---|---|---|---|---|---|---|---|" + "---|" * len(keys) + "---|"]
        for r in rows:
            if not r["seeds_done"] and not r["failed"]:
                lines.append(f"| {r['point']} | {r['engine']} | {r['knob']} | `{r['set'] or '-'}` | 0/{r['seeds_planned']} | "
                             "not yet run |" + " |" * (len(keys) + 3))
                continue
            old = f" ({r['superseded']}{SUPERSEDED_MARK})" if r["superseded"] else ""
            lines.append(f"| {r['point']} | {r['engine']} | {r['knob']} | `{r['set'] or '-'}` | {r['seeds_done']}/{r['seeds_planned']}{old} | "
                         f"{_fmt(r['wall_s'], '.0f')} | {_fmt(r['time_vs_reference'], '.2f')} | {_fmt(r['steps'], '.0f')} | "
                         + " | ".join(_cell(r, k) for k in keys) + f" | {'yes' if r['stable'] else 'NO'} |")
            if r["failed"]:
                lines.append(f"| | | failed: {r['failed'][:300]} |" + " |" * (len(keys) + 6))
        lines += _resolution(rows, len(spec["seeds"] or study["seeds"]))
        if any(r["superseded"] for r in rows):
            lines += ["", f"Runs (n{SUPERSEDED_MARK}): n of them " + SUPERSEDED_NOTE[3:]]
        na: dict[tuple[str, str], list[str]] = {}  # (metric, reason) -> the points it applies to
        for r in rows:
            for k, why in r["not_applicable"].items():
                na.setdefault((k, why), []).append(r["point"])
        if na:
            lines += ["", "n/a: the metric does not apply to these points' specimens (metrics.json gives null and "
                      "this reason):", ""]
            lines += [f"- {LABELS.get(k, k)}, {'every point' if len(pts) == len(rows) else ', '.join(pts)}: {why}"
                      for (k, why), pts in na.items()]
        png = docs / f"accuracy-{sp}.png"
        lines += ["", f"![Pareto: error against wall time, {sp}]({png.name})" if png in plots else
                  "No Pareto plot yet: it needs the reference and one more point.", ""]
    lines += _trades_section(effects)
    if study["presets"]:
        lines += ["## Presets", "", "`sievepack run --preset NAME` (sievepack/presets.toml). Measured as the study "
                  "point each names, on every specimen; error against the reference, over the reference's runs "
                  "done (one run has no spread: its error is not yet told apart from a seed's scatter).", "",
                  "| preset | point | specimen | reference runs | wall (s) | x reference | core porosity error | "
                  "solid-like error | coordination error | grading error (pp) |",
                  "|---|---|---|---|---|---|---|---|---|---|"]
        for name, point in study["presets"].items():
            for r in summary:
                if r["point"] == point:
                    ref = next((q for q in summary if q["specimen"] == r["specimen"] and q["point"] == r["reference"]),
                               None)
                    runs = f"{ref['seeds_done']}/{ref['seeds_planned']}" if ref else "-"
                    lines.append(f"| {name} | {point} | {r['specimen']} | {runs} | {_fmt(r['wall_s'], '.0f')} | "
                                 f"{_fmt(r['time_vs_reference'], '.2f')} | {_fmt(r.get('porosity_bulk_error'))} | "
                                 f"{_fmt(r.get('order.solid_fraction_core_error'))} | "
                                 f"{_fmt(r.get('coordination_mean_error'), '.2f')} | "
                                 f"{_fmt(r.get('grading_max_deviation_pp'), '.1f')} |")
        lines.append("")
    (docs / "accuracy.md").write_text("\n".join(lines) + "\n")
    return [docs / "accuracy.md", docs / "accuracy.csv", docs / "accuracy-trades.json"] + plots


def _records_line(study: dict, records: dict) -> str:
    dates = sorted(r["recorded"] for r in records.values() if r.get("recorded"))
    when = f"recorded {dates[0]}" + (f" to {dates[-1]}" if dates[-1] != dates[0] else "") if dates else "none recorded yet"
    return (f"Runs: {len(records)} {when}, kept in {records_path(study).relative_to(REPO)} (each run's row, resolved scene and a "
            "digest of its deck's commands). The run directories are not committed; a fresh clone reuses a record "
            "only while the scene and the deck it would render now are the same, and runs the point again otherwise.")


def _pareto_plots(study: dict, summary: list[dict], docs: Path) -> list[Path]:
    import matplotlib  # deferred: only the report draws
    matplotlib.use("Agg")
    import matplotlib.pyplot as plt
    import matplotlib.ticker

    paths = []
    for sp, spec in study["specimens"].items():
        rows = [r for r in summary if r["specimen"] == sp and r["wall_s"]]
        keys = [k for k in study["metrics"] if any(r[k + "_error"] is not None for r in rows)]
        stale = docs / f"accuracy-{sp}.png"
        if not keys:  # no reference yet, or nothing beside it: no errors to plot
            stale.unlink(missing_ok=True)
            continue
        fig, axes = plt.subplots(1, len(keys), figsize=(3.6 * len(keys), 3.6), squeeze=False)
        ref = next((r for r in rows if r["point"] == "reference"), None)
        for ax, k in zip(axes[0], keys):
            for i, r in enumerate(rows):
                if r[k + "_error"] is None:
                    continue
                ax.plot(r["wall_s"], r[k + "_error"], "o", color=f"C{i % 10}", label=r["point"])
                ax.annotate(r["point"], (r["wall_s"], r[k + "_error"]), fontsize=6, xytext=(3, 3),
                            textcoords="offset points")
            if ref is not None and ref[k + "_spread"] is not None:
                ax.axhspan(0, ref[k + "_spread"], color="0.85", label="reference seed spread")
            ax.set_xscale("log")
            ax.xaxis.set_minor_formatter(matplotlib.ticker.NullFormatter())  # the minor labels of a short span collide
            ax.set_xlabel("wall time per run (s)")
            ax.set_ylabel(f"{LABELS.get(k, k)} error")
            ax.grid(True, which="both", alpha=0.3)
        axes[0][0].legend(fontsize=6)
        fig.suptitle(spec["title"], fontsize=9)
        fig.tight_layout()
        path = docs / f"accuracy-{sp}.png"
        fig.savefig(path, dpi=110)
        plt.close(fig)
        paths.append(path)
    return paths


def selected(study: dict, names: list[str] | None) -> list[dict]:
    """The points named SPECIMEN/NAME (all of them for none), in the study's order; an unknown name is bad input."""
    if not names:
        return study["points"]
    known = {f"{p['specimen']}/{p['name']}": p for p in study["points"]}
    for n in names:
        if n not in known:
            raise SievepackError(f"--point {n}: no such point of studies/accuracy.toml (SPECIMEN/NAME, e.g. graded/default)")
    return [p for k, p in known.items() if k in names]


def main(argv: list[str] | None = None) -> int:
    ap = argparse.ArgumentParser(prog="python -m sievepack.studies.accuracy", description=__doc__.splitlines()[0])
    ap.add_argument("--scale", default="full", help="full or quick (a few minutes, not a measurement)")
    ap.add_argument("--jobs", type=int, default=1, help="runs at a time, one rank each (with --report: how they were run)")
    ap.add_argument("--report", action="store_true", help="write the documents from the runs already done")
    ap.add_argument("--docs", default=None, help="where the documents go (default docs/, docs/accuracy-quick/)")
    ap.add_argument("--point", action="append", metavar="SPECIMEN/NAME",
                    help="run only this point (repeatable); the report still shows every point")
    args = ap.parse_args(argv)
    t0 = time.perf_counter()
    try:
        study = load(STUDY, args.scale)
        if args.jobs < 1:
            raise SievepackError(f"--jobs must be at least 1, got {args.jobs}")
        records = read_records(study)
        if args.report:
            rows, records = collect(study, records)
        else:
            # seed by seed: a study cut short has every point once before any point has its spread
            points = selected(study, args.point)
            todo = [(p, s) for s in sorted({s for p in points for s in seeds_of(study, p)}) for p in points
                    if s in seeds_of(study, p)]
            print(f"study-accuracy ({args.scale}): {len(todo)} runs, finished ones reused", file=sys.stderr)
            with ThreadPoolExecutor(max_workers=args.jobs) as pool, tqdm(total=len(todo), unit="run") as bar:
                futures = {pool.submit(run_point, study, p, s, records): (p, s) for p, s in todo}
                fresh = []
                for f in as_completed(futures):  # in the order they end: a long run holds back no shorter one's record
                    (p, s), (row, rec) = futures[f], f.result()
                    fresh.append(row)
                    if rec:
                        records[record_key(p, s)] = rec
                        write_records(study, records)  # as each run ends, so a study cut short keeps it
                    bar.update()
            # every point's rows, run now or before; a run that failed now has no record, only its row
            rows, records = collect(study, records)
            have = {(r["specimen"], r["point"], r["seed"]) for r in rows}
            rows += [r for r in fresh if (r["specimen"], r["point"], r["seed"]) not in have]
    except USER_ERRORS as exc:
        print(f"sievepack: error: {exc}", file=sys.stderr)
        return 2
    docs = Path(args.docs) if args.docs else REPO / "docs" / ("" if args.scale == "full" else "accuracy-quick")
    paths = write_report(study, summarise(study, rows), docs, None if args.report else time.perf_counter() - t0,
                         args.jobs, records) + [write_records(study, records)]
    print("wrote " + ", ".join(str(p.relative_to(REPO)) if p.is_relative_to(REPO) else str(p) for p in paths))
    return 0


if __name__ == "__main__":
    raise SystemExit(main())

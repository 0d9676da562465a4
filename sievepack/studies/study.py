"""Parametric studies: one study file names a base scene, one swept key, seeds, and the paper's numbers.

`sievepack study FILE [--scale quick|full] [--jobs J]` runs every (value, seed) point into
runs/STUDY[-quick]/VALUE-sSEED/, reusing points already complete (a metrics.json of a stable
run, or a record in docs/paper/records/STUDY.json that still stands for the point) and redoing
failed or partial ones (the old directory is kept aside, never deleted). Each finished point is
recorded in git as it ends (sievepack/studies/records.py), so a study spans sessions and machines.
It prints the cost before starting and a progress bar while it goes, then writes summary.csv
(one row per point and seed) and report.md (mean +- std per value, set against the paper).

Study file (TOML)::

    [study]
    name = "batch"
    scene = "../scenes/some.toml"        # optional; default: the built-in base case
    key = "insertion.batch_percent"
    values = [1, 2, 5, 10, 20]
    seeds = [1, 2, 3]
    set = []                             # extra --set overrides for every point
    metrics = ["porosity_paper", "coordination_mean"]
    paper = { porosity_paper = "porosity_vs_batch_percent_N5000" }   # keys of paper-results.json
    log_x = false                        # the combined report plots the swept key on a log axis
    overlay = ""                         # and draws one figure over all values: "rdf" or "grading"
    overlay_note = ""                    # text under that figure

    trends = { porosity_paper = { paper = "porosity_vs_batch_percent_N5000", direction = "rises" } }
    peaks = { "rdf_peaks.second_2.r_over_d" = 2.0 }   # where the paper finds a feature (r / d)
    x = [0.8, 0.6, 0.5]                  # the abscissa of each value, where the values are not numbers

    extends = "other.toml"               # optional: that study file with this one's [study] keys over
                                         # its own (`set` joined: the other's, then this one's) and
                                         # this one's [quick] in place of the other's, if it has one

    [quick]                              # what --scale quick changes
    values = [2, 20]
    seeds = [1, 2]
    set = ["particles.count=300"]
"""
from __future__ import annotations

import csv
import json
import math
import sys
from concurrent.futures import ThreadPoolExecutor, as_completed
from pathlib import Path

import numpy as np
from tqdm import tqdm

from sievepack.deck import write_deck
from sievepack.engines import ENGINES
from sievepack.errors import SievepackError
from sievepack.plan import THROUGHPUT_GUESS, deck_plan, plan_cost
from sievepack import cluster
from sievepack.studies import records
from sievepack.restart import run_or_reuse
from sievepack.runner import complete_point, keep_aside, made_from, prepare_run_dir
from sievepack.scene import REPO, load_scene, read_toml

PAPER_RESULTS = REPO.parent / "shared" / "paper" / "paper-results.json"


OVERLAYS = ("", "rdf", "grading")


def load_study(path: str | Path, scale: str = "full") -> dict:
    path = Path(path)
    raw = _extended(path, read_toml(path, "study"))
    st = raw.get("study")
    if not isinstance(st, dict):
        raise SievepackError(f"{path}: needs a [study] table")
    for key in ("name", "key", "values"):
        if key not in st:
            raise SievepackError(f"{path}: study.{key} is required")
    if scale not in ("full", "quick"):
        raise SievepackError(f"--scale must be full or quick, got {scale!r}")
    if st.get("overlay", "") not in OVERLAYS:
        raise SievepackError(f"{path}: study.overlay = {st['overlay']!r}: must be one of {', '.join(map(repr, OVERLAYS))}")
    study = {"name": st["name"], "key": st["key"], "values": list(st["values"]), "seeds": list(st.get("seeds", [1, 2, 3])),
             "set": list(st.get("set", [])), "metrics": list(st.get("metrics", ["porosity_paper", "coordination_mean"])),
             "paper": dict(st.get("paper", {})), "definitions": dict(st.get("definitions", {})),
             "discussion": str(st.get("discussion", "")).strip(), "scale": scale,
             "log_x": bool(st.get("log_x", False)), "overlay": str(st.get("overlay", "")),
             "overlay_note": str(st.get("overlay_note", "")).strip(),
             "source": str(path)}
    study["trends"] = _trends(path, st)
    study["peaks"] = {k: float(v) for k, v in dict(st.get("peaks", {})).items()}
    study["x"] = [float(v) for v in st["x"]] if st.get("x") else None
    study["scene"] = str((path.parent / st["scene"]).resolve()) if st.get("scene") else None
    if scale == "quick":
        q = raw.get("quick", {})
        study["values"] = list(q.get("values", study["values"]))
        study["seeds"] = list(q.get("seeds", study["seeds"][:2]))
        study["set"] = study["set"] + list(q.get("set", []))
        if "values" in q:
            study["x"] = [float(v) for v in q["x"]] if q.get("x") else None
    if study["x"] is not None and len(study["x"]) != len(study["values"]):
        raise SievepackError(f"{path}: study.x gives {len(study['x'])} abscissae for {len(study['values'])} values")
    if len(study["seeds"]) < 1 or not study["values"]:
        raise SievepackError(f"{path}: a study needs at least one value and one seed")
    for v in study["values"]:  # every point's deck is checked before any runs
        _value_plan(study, v)
    return study


def _extended(path: Path, raw: dict) -> dict:
    """A study file with ``study.extends = "OTHER.toml"`` is that file with this one's [study] keys over
    its own (``study.set``: the other's followed by this one's) and this one's other tables, such as
    [quick], in place of the other's where it has them. One level only."""
    parent_name = (raw.get("study") or {}).get("extends")
    if not parent_name:
        return raw
    parent_path = path.parent / parent_name
    if not parent_path.exists():
        raise SievepackError(f"{path}: study.extends = {parent_name!r}: no such file {parent_path}")
    parent = read_toml(parent_path, "study")
    if (parent.get("study") or {}).get("extends"):
        raise SievepackError(f"{path}: study.extends = {parent_name!r} extends another file; extend one that does not")
    out = {**parent, **{k: v for k, v in raw.items() if k != "study"}}
    a, b = dict(parent.get("study", {})), dict(raw["study"])
    out["study"] = {**a, **b, "set": list(a.get("set", [])) + list(b.get("set", []))}
    out["study"].pop("extends")
    return out


def _trends(path: Path, st: dict) -> dict:
    """study.trends: metric -> {"paper": key of paper-results.json, "direction": "rises" | "falls"}."""
    out = {}
    for metric, t in dict(st.get("trends", {})).items():
        if not isinstance(t, dict) or t.get("direction") not in ("rises", "falls") or not t.get("paper"):
            raise SievepackError(f"{path}: study.trends.{metric} must be {{ paper = KEY, direction = \"rises\" or "
                                 f"\"falls\" }}")
        out[metric] = {"paper": str(t["paper"]), "direction": t["direction"]}
    return out


def _toml(v) -> str:
    return json.dumps(v) if isinstance(v, str) else repr(v)


def value_label(v):
    """How a swept value appears in tables: numbers as they are, lists and paths by their folder name."""
    return point_name(v) if isinstance(v, (list, str)) else v


def point_name(v) -> str:
    """A folder name for a swept value: 20 -> '20', [0.012, 0.015] -> '0.012_0.015', '../data/x.csv' -> 'x'."""
    if isinstance(v, list):
        return "_".join(point_name(x) for x in v)
    if isinstance(v, str) and ("/" in v or v.endswith(".csv")):
        v = Path(v).stem
    return "".join(c if c.isalnum() or c in ".-" else "_" for c in str(v))


def study_dir(study: dict) -> Path:
    return REPO / "runs" / (study["name"] + ("-quick" if study["scale"] == "quick" else ""))


def records_path(study: dict) -> Path:
    """The study's records in git: docs/paper/records/NAME.json (docs/paper-quick/... at the quick scale)."""
    return REPO / "docs" / ("paper" if study["scale"] == "full" else "paper-quick") / "records" / f"{study['name']}.json"


def record_key(v, s) -> str:
    return f"{point_name(v)}-s{s}"


def point_record(point_dir: Path, metrics: dict) -> dict | None:
    """The record of a finished point (sievepack/studies/records.py): its metrics without this machine's
    paths, when it ran, and what the report's overlays draw (g(r), and the grading by mass)."""
    kept = records.portable_metrics(metrics)
    extra = {}
    man = point_dir / "manifest.json"
    if man.exists():
        info = json.loads(man.read_text())
        extra = {k: info[k] for k in ("started", "finished", "np_ranks") if info.get(k) is not None}
    if (point_dir / "atoms.dump").exists() and (point_dir / "plan.json").exists():
        periodic = bool(json.loads((point_dir / "plan.json").read_text()).get("periodic"))
        extra.update(overlay_curves(point_dir / "atoms.dump", metrics, periodic))
    return records.new_record(point_dir, metrics=kept, **extra)


def overlay_curves(dump: Path, m: dict, periodic: bool = False) -> dict:
    """g(r) out to 3 mean diameters, and percent passing by mass at the table's scale where the point has a table."""
    from gsd.grading import passing_curve
    from postproc.dumps import last_frame
    from postproc.metrics import rdf

    fr = last_frame(dump)
    pos = np.column_stack([fr["x"], fr["y"], fr["z"]])
    (x0, x1), (y0, y1) = m["footprint_m"]
    out = {}
    if m.get("h_ave_m"):
        g = rdf(pos, fr["radius"], ((x0, x1), (y0, y1)), m["floor_z_m"], m["floor_z_m"] + m["h_ave_m"],
                periodic=periodic)
        x, y = np.asarray(g["r_over_d"], float), np.asarray(g["g"], float)
        keep = x <= 3.0
        out["rdf_curve"] = {"r_over_d": np.round(x[keep], 4).tolist(), "g": np.round(y[keep], 4).tolist()}
    gsd = m.get("gsd", {})
    if gsd.get("table"):
        diam = 2 * fr["radius"] / gsd.get("size_scale", 1.0)
        d = grading_grid(gsd["target"]["d_min_m"], gsd["target"]["d_max_m"])
        pm, _ = passing_curve(diam, d)
        out["grading_curve"] = {"d_m": np.round(d, 8).tolist(), "passing_mass": np.round(pm, 3).tolist()}
    return out


def grading_grid(d_min: float, d_max: float) -> np.ndarray:
    """The sizes a grading overlay is drawn at (m, at the table's scale)."""
    return np.geomspace(d_min * 0.8, d_max * 1.25, 300)


def point_scene(study: dict, v, s):
    return load_scene(study["scene"], _point_overrides(study, v, s))


def point_result(study: dict, v, s, kept: dict | None = None) -> dict | None:
    """The metrics of a finished point of the study, or None (not run, failed, or made from another scene).

    From its run directory when that holds a finished run of the scene, else from a record that still
    stands for it (``kept``: the study's records, read when not given). A run of the same physics
    recorded by another study counts too (the count study's N = 5000 is the batch study's 2 %)."""
    rec = point_record_of(study, v, s, kept)
    return rec["metrics"] if rec else None


def point_record_of(study: dict, v, s, kept: dict | None = None) -> dict | None:
    """The record of a finished point (made now from its run directory, or one already kept), or None."""
    point = study_dir(study) / record_key(v, s)
    scene = point_scene(study, v, s)
    done = complete_point(point)
    if done and made_from(point, scene):
        return point_record(point, done) or {"metrics": done}
    kept = read_records(study) if kept is None else kept
    return records.find(scene, kept.get(record_key(v, s)), exclude=records_path(study))


def read_records(study: dict) -> dict:
    return records.read(records_path(study))


def write_records(study: dict, kept: dict) -> Path:
    return records.write(records_path(study), kept)


def estimate(study: dict) -> dict:
    """Runs still to do, spheres per run, and an estimated time from the throughput of this study's runs so far."""
    todo, cost, rates, spheres = 0, 0.0, [], []
    for v in study["values"]:
        plan = _value_plan(study, v)
        spheres.append(plan["n"])
        point_cost = plan_cost(plan)
        for s in study["seeds"]:
            done = point_result(study, v, s)
            if done:
                rates.append(done["particle_steps_per_s"])
            else:
                todo += 1
                cost += point_cost
    rate = float(np.median(rates)) if rates else THROUGHPUT_GUESS
    return {"runs": len(study["values"]) * len(study["seeds"]), "todo": todo, "estimated_s": cost / rate,
            "rate": rate, "spheres": (min(spheres), max(spheres))}


def _point_overrides(study: dict, v, s) -> list[str]:
    return study["set"] + [f"{study['key']}={_toml(v)}", f"insertion.seed={s}", f"scene.name={study['name']}"]


def _value_plan(study: dict, v) -> dict:

    return deck_plan(load_scene(study["scene"], study["set"] + [f"{study['key']}={_toml(v)}"]))


def emit_slurm(path, scale: str = "full", np_ranks: int = 1, nodes: int | None = None,
               module: str | None = None) -> Path:
    """Render every point still to do and write STUDY_DIR/study.sbatch, a Slurm array running them.

    Each array task runs one point's deck in that point's directory, exactly as `sievepack run`
    would, with its engine's launcher (sievepack/cluster.py), and records how it went in
    cluster-run.txt. `sievepack study FILE --collect` then judges and measures them. Finished
    points are not rendered again, and nothing existing is overwritten (a partial point is
    renamed aside).
    """

    study = load_study(path, scale)
    cluster.check_ranks(np_ranks, nodes)
    out = study_dir(study)
    out.mkdir(parents=True, exist_ok=True)
    rate = estimate(study)["rate"]
    lines, longest = [], 0.0
    for v in study["values"]:
        for s in study["seeds"]:
            point = f"{point_name(v)}-s{s}"
            if point_result(study, v, s):
                continue
            scene = load_scene(study["scene"], _point_overrides(study, v, s))
            plan = deck_plan(scene)
            engine = ENGINES[plan["engine"]]
            run_dir = prepare_run_dir(out / point, force=True)
            write_deck(run_dir, scene, plan)
            cluster.write_manifest(run_dir, scene, engine, np_ranks)
            lines.append(f"{point}\t{engine.log}\t{cluster.launch(engine, np_ranks)}")
            longest = max(longest, plan_cost(plan) / rate)
    if not lines:
        raise SievepackError(f"{out}: every point of {study['name']} is complete already; nothing to submit")
    (out / "points.txt").write_text("\n".join(lines) + "\n")
    text = cluster.script("array.sh.j2", np_ranks, nodes, module, name=study["name"], scale=scale, n=len(lines),
                          time=cluster.time_limit(longest / np_ranks), source=study["source"])
    target = out / "study.sbatch"
    keep_aside(target)
    target.write_text(text)
    return target


def collect(path, scale: str = "full") -> dict:
    """Judge and measure the points a cluster ran (cluster-run.txt present), then write the study report."""

    study = load_study(path, scale)
    out = study_dir(study)
    rows, kept = [], read_records(study)
    for v in study["values"]:
        for s in study["seeds"]:
            point_dir = out / f"{point_name(v)}-s{s}"
            rec = point_record_of(study, v, s, kept)
            m = rec["metrics"] if rec else cluster.conclude_cluster_run(point_dir)
            if m is None:
                m = {"stable": False, "failed": f"{point_dir}: not run yet (no {cluster.MARKER})"}
            elif rec is None and complete_point(point_dir):
                rec = point_record(point_dir, m)
            if rec:
                kept[record_key(v, s)] = rec
            rows.append(_row(study, v, s, m))
    write_records(study, kept)
    return _finish(study, rows, out)


def _row(study: dict, v, s, m: dict) -> dict:
    row = {"value": v, "seed": s, "stable": m.get("stable", False), "failed": m.get("failed", ""),
           "wall_s": m.get("wall_s"), **{k: metric_value(m, k) for k in study["metrics"]}}
    if row["stable"]:  # why a finished point has no value of a metric, as its metrics.json says
        row.update({k + "_note": metric_note(m, k) for k in study["metrics"] if row[k] is None and metric_note(m, k)})
    return row


def metric_value(metrics: dict, key: str):
    """A metrics.json value by key; a dotted key reaches into a section ('fabric.anisotropy_horizontal')."""
    value = metrics
    for part in key.split("."):
        if not isinstance(value, dict):
            return None
        value = value.get(part)
    return value


def metric_note(metrics: dict, key: str) -> str | None:
    """Why a metrics.json value is null: its `KEY_note`, else its section's `core_note` or the run's
    `core_box_note` (a core measure), or its section's `note` ('voronoi.porosity_cells' -> voronoi.note);
    None when none is given. A key the run's metrics do not hold at all is a metric added after the run
    was analysed (its record kept what there was then)."""
    top = key.split(".")[0]
    if top not in metrics:
        return (f"not in the record of this run: it was analysed before `{top}` existed (`sievepack analyze` of "
                "its run directory, or a rerun, reads it)")
    section, _, leaf = key.rpartition(".")
    container = metric_value(metrics, section) if section else metrics
    if not isinstance(container, dict):
        return None
    core = ("core_note", "core_box_note") if leaf.endswith("_core") else ()
    for k in (leaf + "_note", *core, "note" if section else ""):
        if k and container.get(k):
            return str(container[k])
    return None


def _finish(study: dict, rows: list[dict], out: Path) -> dict:
    rows.sort(key=lambda r: (study["values"].index(r["value"]), r["seed"]))
    for r in rows:
        r["value"] = value_label(r["value"])
    summary = summarise(study, rows)
    write_outputs(study, rows, summary, out)
    return {"dir": str(out), "rows": rows, "summary": summary}


def run_study(path, scale: str = "full", jobs: int = 1, progress: bool = True, plots: bool = True) -> dict:
    study = load_study(path, scale)
    if jobs < 1:
        raise SievepackError(f"--jobs must be at least 1, got {jobs}")
    est = estimate(study)
    lo, hi = est["spheres"]
    print(f"study {study['name']} ({scale}): {est['runs']} runs of {lo if lo == hi else f'{lo}-{hi}'} spheres, "
          f"{est['todo']} to do, about {est['estimated_s'] / max(jobs, 1) / 60:.1f} min with {jobs} job(s) "
          f"at {est['rate']:.3g} particle-steps/s per run", file=sys.stderr)
    out = study_dir(study)
    out.mkdir(parents=True, exist_ok=True)
    points = [(v, s) for v in study["values"] for s in study["seeds"]]
    kept = read_records(study)

    def one(v, s):
        rec = point_record_of(study, v, s, kept)
        if rec:
            return v, s, rec["metrics"], rec
        point = out / record_key(v, s)
        m = run_or_reuse(study["scene"], _point_overrides(study, v, s), point, plots=plots)
        done = complete_point(point)
        return v, s, m, (point_record(point, done) if done else None)

    rows = []
    bar = None
    if progress:
        bar = tqdm(total=len(points), unit="run", desc=study["name"])
    with ThreadPoolExecutor(max_workers=jobs) as pool:
        for fut in as_completed([pool.submit(one, v, s) for v, s in points]):
            v, s, m, rec = fut.result()
            rows.append(_row(study, v, s, m))
            if rec and kept.get(record_key(v, s)) != rec:
                kept[record_key(v, s)] = rec
                write_records(study, kept)  # as each point ends, so a study cut short keeps it
            if bar is not None:
                bar.update()
    if bar is not None:
        bar.close()
    return _finish(study, rows, out)


def paper_values(study: dict) -> dict:
    """metric -> {value: paper number} from paper-results.json (numbers the paper printed)."""
    if not PAPER_RESULTS.exists():
        return {}
    reported = json.loads(PAPER_RESULTS.read_text()).get("reported_results", {})
    out = {}
    for metric, key in study["paper"].items():
        entry = reported.get(key, {})
        out[metric] = {k: v for k, v in entry.items() if isinstance(v, (int, float))}
    return out


def summarise(study: dict, rows: list[dict]) -> list[dict]:
    paper = paper_values(study)
    out = []
    for v in study["values"]:
        v = value_label(v)
        pts = [r for r in rows if r["value"] == v]
        row = {"value": v, "runs": len(pts), "stable": sum(bool(r["stable"]) for r in pts)}
        for k in study["metrics"]:
            xs = [r[k] for r in pts if r.get(k) is not None and r["stable"]]
            row[k + "_mean"] = float(np.mean(xs)) if xs else None
            row[k + "_std"] = float(np.std(xs, ddof=1)) if len(xs) > 1 else None
            row[k + "_note"] = next((r[k + "_note"] for r in pts if r.get(k + "_note")), None) if not xs else None
            ref = paper.get(k, {}).get(_paper_key(v))
            row[k + "_paper"] = ref
            row[k + "_diff"] = (row[k + "_mean"] - ref) if ref is not None and row[k + "_mean"] is not None else None
        out.append(row)
    return out


def _paper_key(v) -> str:
    return str(int(v)) if isinstance(v, float) and v.is_integer() else str(v)


def write_outputs(study: dict, rows, summary, out: Path) -> None:
    with open(out / "summary.csv", "w", newline="") as fh:
        # every row's keys: a note (why a value does not apply) is only in the rows it applies to
        w = csv.DictWriter(fh, fieldnames=list(dict.fromkeys(k for r in rows for k in r)))
        w.writeheader()
        w.writerows(rows)
    fmt = lambda x, f=".3f": "" if x is None or (isinstance(x, float) and math.isnan(x)) else format(x, f)  # noqa: E731
    lines = [f"# Study {study['name']} ({study['scale']} scale)", "",
             f"{study['key']} swept over {study['values']}, seeds {study['seeds']}; base "
             f"{study['scene'] or 'the built-in base case'} with {study['set'] or 'no overrides'}. "
             "Paper values from ../shared/paper/paper-results.json (only those printed in the text).", ""]
    for k in study["metrics"]:
        lines += [f"## {k}", "", "| value | ours (mean +- std) | paper | difference | stable runs |", "|---|---|---|---|---|"]
        for r in summary:
            lines.append(f"| {r['value']} | {fmt(r[k + '_mean'])} +- {fmt(r[k + '_std'])} | {fmt(r[k + '_paper'])} | "
                         f"{fmt(r[k + '_diff'], '+.3f')} | {r['stable']}/{r['runs']} |")
        lines.append("")
    failed = [r for r in rows if r["failed"]]
    if failed:
        lines += ["## Failed points", ""] + [f"- {r['value']} seed {r['seed']}: {r['failed']}" for r in failed]
    (out / "report.md").write_text("\n".join(lines) + "\n")

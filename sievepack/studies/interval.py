"""Is one run's core-porosity interval honest? Replicate seeds against the interval each run claims.

A user has one specimen, so the interval on its core porosity (``porosity_bulk_uncertainty``, a
95 % half-width) must come from that run alone. This study checks it against what it claims to
describe: for each specimen of studies/interval.toml, eight seeds of the same scene; the seed
standard deviation of ``porosity_bulk`` against the mean standard error the runs claim
(``porosity_bulk_standard_error``). A ratio near 1 is an honest interval; under 1 the interval is
too wide, over 1 too narrow. With n seeds the ratio itself scatters by about 1/sqrt(2 (n - 1))
(27 % at n = 8), so 0.67-1.5 is the band asked of it.

Every finished run leaves a record in docs/interval-runs.json (sievepack/studies/records.py), so
the study resumes on any clone. ``--reanalyze`` measures the runs there are on this machine again
with the current postproc (an estimator changed, no solver run) and records them anew.

    python -m sievepack.studies.interval [--scale quick] [--jobs J] [--report] [--reanalyze]
"""
from __future__ import annotations

import argparse
import json
import math
import sys
from concurrent.futures import ThreadPoolExecutor, as_completed
from pathlib import Path

import numpy as np

from postproc.scatter import specimen_kind
from sievepack.errors import USER_ERRORS, SievepackError
from sievepack.plan import deck_plan
from sievepack.restart import run_or_reuse
from sievepack.runner import complete_point, made_from
from sievepack.scene import REPO, load_scene, read_toml
from sievepack.studies import records

STUDY = REPO / "studies" / "interval.toml"
LIKE_SPECIMENS = REPO / "postproc" / "like-specimens.json"  # shipped with postproc: every run's report reads it
BAND = (0.67, 1.5)


def load(path: Path = STUDY, scale: str = "full") -> dict:
    raw = read_toml(path, "study")
    if scale not in ("full", "quick"):
        raise SievepackError(f"--scale must be full or quick, got {scale!r}")
    st, quick = raw.get("study", {}), raw.get("quick", {})
    specimens = {}
    for name, spec in raw.get("specimens", {}).items():
        scene = str((path.parent / spec["scene"]).resolve()) if spec.get("scene") else None
        overrides = list(quick.get(name, spec.get("set", []))) if scale == "quick" else list(spec.get("set", []))
        specimens[name] = {"scene": scene, "title": spec.get("title", name), "set": overrides,
                           "seeds": list(spec["seeds"]) if spec.get("seeds") and scale == "full" else None,
                           "accuracy_point": spec.get("accuracy_point")}
    seeds = list(quick.get("seeds", [1, 2])) if scale == "quick" else list(st.get("seeds", []))
    if len(seeds) < 2 or not specimens:
        raise SievepackError(f"{path}: needs [specimens.*] and at least two seeds")
    return {"name": st.get("name", "interval"), "scale": scale, "seeds": seeds, "specimens": specimens}


def seeds_of(study: dict, specimen: str) -> list[int]:
    """A specimen's seeds: its own where it names them, else the study's."""
    return study["specimens"][specimen]["seeds"] or study["seeds"]


def records_path(study: dict) -> Path:
    return REPO / "docs" / ("interval-runs.json" if study["scale"] == "full" else "interval-quick/interval-runs.json")


def run_dir(study: dict, specimen: str, seed: int) -> Path:
    return REPO / "runs" / (study["name"] + ("-quick" if study["scale"] == "quick" else "")) / specimen / f"s{seed}"


def scene_of(study: dict, specimen: str, seed: int):
    spec = study["specimens"][specimen]
    return load_scene(spec["scene"], spec["set"] + [f"insertion.seed={seed}"])


def _from_dir(study: dict, specimen: str, seed: int) -> dict | None:
    out = run_dir(study, specimen, seed)
    m = complete_point(out)
    if not (m and made_from(out, scene_of(study, specimen, seed))):
        return None
    before = out / "metrics.json.before-reanalysis"  # what the run claimed when it ran, if measured again since
    kept = {}
    if before.exists():
        old = json.loads(before.read_text())
        kept["before"] = {k: old.get(k) for k in ("porosity_bulk", "porosity_bulk_standard_error", "porosity_bulk_blocks")}
    return records.new_record(out, metrics=records.portable_metrics(m), **kept)


def point(study: dict, specimen: str, seed: int, kept: dict) -> dict | None:
    """The record of a finished run: made now from its directory, else one kept that still stands, else None."""
    rec = _from_dir(study, specimen, seed)
    if rec:
        return rec
    old = kept.get(f"{specimen}/s{seed}")
    return old if records.still_valid(old, scene_of(study, specimen, seed)) else None


def run_one(study: dict, specimen: str, seed: int, kept: dict) -> dict | None:
    rec = point(study, specimen, seed, kept)
    if rec:
        return rec
    spec = study["specimens"][specimen]
    run_or_reuse(spec["scene"], spec["set"] + [f"insertion.seed={seed}"], run_dir(study, specimen, seed),
                 progress=False, label=f"{specimen} s{seed}")
    return _from_dir(study, specimen, seed)


def reanalyze(study: dict) -> int:
    """Measure every finished run on this machine again with the current postproc; how many were."""
    from postproc.analyze import analyze_run

    n = 0
    for specimen in study["specimens"]:
        for seed in seeds_of(study, specimen):
            out = run_dir(study, specimen, seed)
            if not (out / "metrics.json").exists():
                continue
            old = json.loads((out / "metrics.json").read_text())
            base = {k: v for k, v in old.items() if k in ("n_requested", "steps", "wall_s", "stable", "stability_ratio",
                                                           "stability_ratio_at_stop", "stability_threshold",
                                                           "stability_definition", "dt", "dt_critical", "time_scales",
                                                           "timestep_warnings", "batches", "phases",
                                                           "particle_steps_per_s", "dem_limits")}
            first = out / "metrics.json.before-reanalysis"
            if first.exists():  # measured again before: the run's own claim is kept, this one dropped
                (out / "metrics.json").unlink()
            else:
                (out / "metrics.json").rename(first)
            analyze_run(out, plots=False, base=base)
            n += 1
    return n


def table(study: dict, kept: dict) -> list[dict]:
    """Per specimen: seeds, mean porosity, seed standard deviation, mean claimed standard error, ratio."""
    rows = []
    kept = {**kept, **accuracy_records(study)}
    for specimen, spec in study["specimens"].items():
        recs = [kept[k] for s in seeds_of(study, specimen) if (k := f"{specimen}/s{s}") in kept]
        # a record of an earlier deck of the same scene is counted, and marked (records.superseded)
        old = sum(1 for s in seeds_of(study, specimen) if records.superseded(kept.get(f"{specimen}/s{s}"), scene_of(study, specimen, s)))
        ms = [r["metrics"] for r in recs]
        old_se = [r["before"]["porosity_bulk_standard_error"] for r in recs
                  if (r.get("before") or {}).get("porosity_bulk_standard_error") is not None]
        p = [m["porosity_bulk"] for m in ms if m.get("porosity_bulk") is not None]
        se = [m["porosity_bulk_standard_error"] for m in ms if m.get("porosity_bulk_standard_error") is not None]
        blocks = [m.get("porosity_bulk_blocks") for m in ms if m.get("porosity_bulk_blocks")]
        std = float(np.std(p, ddof=1)) if len(p) > 1 else None
        mean_se = float(np.mean(se)) if se else None
        ratio = std / mean_se if std is not None and mean_se else None
        before = float(np.mean(old_se)) if old_se else None
        rows.append({"specimen": specimen, "title": spec["title"], "seeds": len(p), "superseded": old,
                     "mean": float(np.mean(p)) if p else None,
                     "seed_std": std, "claimed_se": mean_se, "ratio": ratio, "claimed_se_before": before,
                     "ratio_before": std / before if std is not None and before else None,
                     "unclaimed": sum(1 for m in ms if m.get("porosity_bulk") is not None
                                      and m.get("porosity_bulk_standard_error") is None),
                     "note": next((m.get("porosity_bulk_uncertainty_note") for m in ms
                                   if m.get("porosity_bulk_uncertainty_note")), None),
                     "ratio_band": None if len(p) < 2 else 1.0 / math.sqrt(2 * (len(p) - 1)),
                     "honest": None if ratio is None else BAND[0] <= ratio <= BAND[1],
                     "blocks": int(np.median(blocks)) if blocks else None,
                     # each run's own claim against the seeds' scatter: what one run, all a user sees, gets
                     "run_ratios": [s / std for s in se] if std else [],
                     "solver_s": float(sum(m.get("wall_s") or 0 for m in ms)),
                     **_kind(study, specimen, ms)})
        q = rows[-1]["run_ratios"]
        rows[-1]["one_run_factor"] = max(max(q), 1 / min(q)) if q else None
    return rows


def accuracy_records(study: dict) -> dict:
    """The records of a specimen another study runs (``accuracy_point``: the accuracy study's 4.1 d_max cell), in
    this study's form: its rows' core porosity and claimed interval (1.96 standard errors) as metrics."""
    from sievepack.studies import accuracy

    out = {}
    for specimen, spec in study["specimens"].items():
        if not spec.get("accuracy_point"):
            continue
        acc = accuracy.read_records(accuracy.load(accuracy.STUDY, study["scale"]))
        for seed in seeds_of(study, specimen):
            rec = acc.get(f"{spec['accuracy_point']}-s{seed}")
            if not rec or not rec["row"].get("stable"):
                continue
            row, half = rec["row"], rec["row"].get("porosity_bulk_uncertainty")
            out[f"{specimen}/s{seed}"] = {
                "scene": rec["scene"], "deck_sha256": rec["deck_sha256"], "recorded": rec.get("recorded"),
                "from": f"docs/accuracy-runs.json, {spec['accuracy_point']}-s{seed}",
                "metrics": {"porosity_bulk": row.get("porosity_bulk"), "wall_s": row.get("wall_s"),
                            "porosity_paper": row.get("porosity_paper"),
                            "porosity_bulk_standard_error": None if half is None else half / 1.96,
                            "porosity_bulk_uncertainty_note": (row.get("notes") or {}).get("porosity_bulk_uncertainty")}}
    return out


def _kind(study: dict, specimen: str, ms: list[dict]) -> dict:
    """A specimen's sides, grading, median core depth and its core's narrower side, in d_max: what a run is matched
    to it by. The depth from the runs' core boxes, or where their records keep none (the accuracy study's rows), from
    their Eq. 15 height, the solid volume over the area and 1 - porosity_paper, less the 4 d_max the core keeps
    clear of floor and surface (on the demo's cell that reads 1.39 d_max where its core boxes are 1.25 deep)."""
    scene = scene_of(study, specimen, seeds_of(study, specimen)[0])
    plan = deck_plan(scene)
    radii = np.array(plan["sizes"]["radii"])
    d_max = 2 * radii.max()
    periodic = scene["box"]["sides"] == "periodic"
    area = scene["box"]["width"] * scene["box"]["depth"]
    solid = scene["particles"]["count"] * float(np.sum(np.array(plan["sizes"]["number_fractions"]) * 4 / 3 * np.pi * radii ** 3))
    depths = [(m["core_box_m"][2][1] - m["core_box_m"][2][0]) / d_max for m in ms if m.get("core_box_m")] or \
        [solid / (area * (1 - m["porosity_paper"])) / d_max - 4 for m in ms if m.get("porosity_paper") is not None]
    depth = float(np.median(depths)) if depths else None
    side = min(scene["box"]["width"], scene["box"]["depth"]) / d_max
    return {**specimen_kind(periodic, radii), "core_depth_dmax": depth,
            "core_width_dmax": side if periodic else side - 4}


LIKE_KEYS = ("specimen", "title", "sides", "grading", "core_depth_dmax", "core_width_dmax", "seeds", "mean", "seed_std",
             "one_run_factor")


def write_like_specimens(rows: list[dict], path: Path = LIKE_SPECIMENS) -> Path:
    """The table a run's report takes its like specimen's seed scatter from (postproc.scatter)."""
    kept = [{k: r[k] for k in LIKE_KEYS} for r in rows if r["seed_std"] is not None and r["core_depth_dmax"]]
    path.write_text(json.dumps({"written_by": "python -m sievepack.studies.interval --report",
                                "specimens": kept}, indent=1) + "\n")
    return path


def write_report(study: dict, rows: list[dict], docs: Path) -> Path:
    fmt = lambda x, f=".4f": "n/a" if x is None else format(x, f)  # noqa: E731
    lines = ["# The core porosity's interval against replicate seeds", "",
             "Written by `python -m sievepack.studies.interval` (sievepack/studies/interval.py) from the records in "
             f"{records_path(study).relative_to(REPO)}. Per specimen: the seed standard deviation of the core "
             "porosity (`porosity_bulk`) against the mean of the standard errors the runs claim "
             "(`porosity_bulk_standard_error`; the 95 % half-width `porosity_bulk_uncertainty` is 1.96 of it). "
             f"Honest when the ratio lies in {BAND[0]}-{BAND[1]} (with n seeds the ratio scatters by about "
             "1/sqrt(2 (n - 1)) of itself).", "",
             "Before: what the runs claimed when they ran (on the first three specimens the batch-means estimate on "
             "blocks of max(d_max, 3 d_mean), up to 4 per axis; on the demo's cell the blocks' power law below). Now: "
             "in a walled box, the spread of block means at every grid from half that block up, scaled to one block "
             "by its fitted power law; in a periodic cell, whose core box is the whole period wide, the same read "
             "from slabs of the whole period, 2 to 8 of them across the core (docs/metrics.md, The interval).", "",
             "| specimen | seeds | mean porosity | seed std | claimed s.e. before | ratio before | claimed s.e. now "
             "| ratio now | honest now | solver time (min) |",
             "|---|---|---|---|---|---|---|---|---|---|"]
    for r in rows:
        honest = ("n/a: no interval claimed" if r["claimed_se"] is None else "n/a" if r["honest"] is None else
                  ("yes" if r["honest"] else "no"))
        seeds = f"{r['seeds']}" + (f" ({r['superseded']}{records.SUPERSEDED_MARK})" if r.get("superseded") else "")
        lines.append(f"| {r['title']} | {seeds} | {fmt(r['mean'])} | {fmt(r['seed_std'])} | "
                     f"{fmt(r['claimed_se_before'])} | {fmt(r['ratio_before'], '.2f')} | {fmt(r['claimed_se'])} | "
                     f"{fmt(r['ratio'], '.2f')} | {honest} | {r['solver_s'] / 60:.0f} |")
    lines += ["", "### One run's claim", "",
              "The ratio above is honest on average; a user sees one run. Each run's claimed standard error over the "
              "seeds' standard deviation, run by run (1 is exact, over 1 the run claims too wide an interval, under 1 too narrow; within a factor of 2 is 0.5-2):", "",
              "| specimen | runs claiming | lowest | highest | within a factor of 2 |", "|---|---|---|---|---|"]
    for r in rows:
        q = r.get("run_ratios") or []
        inside = sum(1 for x in q if 0.5 <= x <= 2.0)
        lines.append(f"| {r['title']} | {len(q)} | {fmt(min(q) if q else None, '.2f')} | {fmt(max(q) if q else None, '.2f')} | "
                     + (f"{inside} of {len(q)}" if q else "n/a") + " |")
    lines.append("")
    for r in rows:
        q = r.get("run_ratios") or []
        if q:
            worst = max(max(q), 1 / min(q))
            lines.append(f"- {r['title']}: one run's interval is good to a factor of {worst:.1f}"
                         + (" (within 2 for every run)" if worst <= 2 else ", not 2"))
    lines += ["", "A run's interval comes from few blocks or slabs (a core box a few grains across), and the spread of "
              "a few means is itself uncertain by about 1/sqrt(2 (k - 1)) of itself; on the mono periodic cell some "
              "runs' slab spreads, scaled by their fitted power law, read 10-70x too small. One run cannot know its own "
              "error to a factor of 2 on any of these specimens, so every run's report and headline also give the "
              "scatter measured on the seeds of the specimen above most like it (`porosity_bulk_seed_scatter`: the "
              "same sides and kind of grading, the nearest core box in depth and width; its 95 % half-width for one run, t(0.975, "
              "n - 1) s sqrt(1 + 1/n)), from postproc/like-specimens.json, which this study writes. Where a factor "
              "of 2 matters, take that figure, or run seeds of the scene itself (`sievepack study`). "
              "The 4.1 d_max cell is the accuracy study's point demo/width0.4, its records read from "
              "docs/accuracy-runs.json (their claimed s.e. is the recorded 95 % half-width over 1.96)."]
    lines += [""] + [f"- {r['title']}: {r['unclaimed']} of {r['seeds']} runs claim no interval now: {r['note']}"
                     for r in rows if r["unclaimed"]]
    if any(r.get("superseded") for r in rows):
        lines += ["", f"Seeds (n{records.SUPERSEDED_MARK}): n of them " + records.SUPERSEDED_NOTE[3:]]
    docs.mkdir(parents=True, exist_ok=True)
    out = docs / "interval.md"
    out.write_text("\n".join(lines) + "\n")
    return out


def main(argv: list[str] | None = None) -> int:
    ap = argparse.ArgumentParser(prog="python -m sievepack.studies.interval", description=__doc__.splitlines()[0])
    ap.add_argument("--scale", default="full", help="full or quick (a few minutes, not a measurement)")
    ap.add_argument("--jobs", type=int, default=1, help="runs at a time, one rank each")
    ap.add_argument("--report", action="store_true", help="write docs/interval.md from the records; run nothing")
    ap.add_argument("--reanalyze", action="store_true", help="measure this machine's runs again (no solver), then report")
    ap.add_argument("--specimen", action="append", help="run only this specimen (repeatable)")
    args = ap.parse_args(argv)
    try:
        study = load(STUDY, args.scale)
        if args.jobs < 1:
            raise SievepackError(f"--jobs must be at least 1, got {args.jobs}")
        unknown = set(args.specimen or []) - set(study["specimens"])
        if unknown:
            raise SievepackError(f"--specimen {sorted(unknown)[0]}: no such specimen in {STUDY.relative_to(REPO)} "
                                 f"({', '.join(study['specimens'])})")
        kept = records.read(records_path(study))
        if args.reanalyze:
            print(f"reanalysed {reanalyze(study)} runs", file=sys.stderr)
        # a specimen another study runs is read from its records, never run here
        names = [n for n in (args.specimen or list(study["specimens"])) if not study["specimens"][n]["accuracy_point"]]
        # seed by seed, so a study cut short has every specimen's first seeds
        todo = [(sp, s) for s in sorted({s for sp in names for s in seeds_of(study, sp)}) for sp in names
                if s in seeds_of(study, sp)]
        work = (lambda sp, s: point(study, sp, s, kept)) if args.report or args.reanalyze else \
            (lambda sp, s: run_one(study, sp, s, kept))
        with ThreadPoolExecutor(max_workers=args.jobs) as pool:
            futures = {pool.submit(work, sp, s): (sp, s) for sp, s in todo}
            for f in as_completed(futures):
                sp, s = futures[f]
                rec = f.result()
                if rec:
                    kept[f"{sp}/s{s}"] = rec
                    records.write(records_path(study), kept)  # as each run ends
                    print(f"{sp} s{s}: porosity {rec['metrics'].get('porosity_bulk')}", file=sys.stderr)
                elif not (args.report or args.reanalyze):
                    print(f"{sp} s{s}: no stable run (see {run_dir(study, sp, s)})", file=sys.stderr)
    except USER_ERRORS as exc:
        print(f"sievepack: error: {exc}", file=sys.stderr)
        return 2
    docs = REPO / "docs" / ("" if args.scale == "full" else "interval-quick")
    rows = table(study, kept)
    print(f"wrote {write_report(study, rows, docs)}")
    if args.scale == "full":
        print(f"wrote {write_like_specimens(rows)}")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())

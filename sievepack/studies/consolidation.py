"""What consolidation's numerical choices cost and trade: studies/consolidation.toml -> docs/consolidation-accuracy.md.

Each variant (a loading rate, a level tolerance, a stiffness) is run on every seed and compared with the
baseline of the same seed at the top level: the core box's void ratio, the whole specimen's, and K0; and
what the consolidation cost (its levels' wall time, its steps). The rate and tolerance variants
consolidate the baseline's own deposited specimen (`sievepack consolidate`), so they differ in the
loading alone. Every finished point leaves a record in docs/consolidation-runs.json as it finishes
(sievepack/studies/records.py), reused by any clone while its scene and deck are the same.

    python -m sievepack.studies.consolidation [--scale quick] [--jobs J] [--report]
"""
from __future__ import annotations

import argparse
import json
import math
import statistics
import sys
import threading
import time
from concurrent.futures import ThreadPoolExecutor, as_completed
from pathlib import Path

from sievepack.deck import deck_digest, render_deck
from sievepack.errors import USER_ERRORS, SievepackError
from sievepack.plan import deck_plan
from sievepack.restart import START_FILE, consolidate_run, run_or_reuse
from sievepack.runner import complete_point, made_from, same_physics
from sievepack.scene import REPO, load_scene, read_toml
from sievepack.studies import records

STUDY = REPO / "studies" / "consolidation.toml"
T95 = {2: 12.71, 3: 4.30, 4: 3.18, 5: 2.78, 6: 2.57}  # Student's t, two-sided 95 %, by the number of pairs
QUANTITIES = (("void_ratio", "e (core box)", 4), ("void_ratio_specimen", "e (whole specimen)", 4), ("k0", "K0 (core)", 3))


def load(path: Path = STUDY, scale: str = "full") -> dict:
    raw = read_toml(path, "study")
    if scale not in ("full", "quick"):
        raise SievepackError(f"--scale must be full or quick, got {scale!r}")
    st, quick = raw.get("study", {}), raw.get("quick", {})
    if "scene" not in st or "baseline" not in raw.get("variants", {}):
        raise SievepackError(f"{path}: needs study.scene and [variants.baseline]")
    q = scale == "quick"
    return {"name": st.get("name", "consolidation") + ("-quick" if q else ""), "scale": scale,
            "scene": str((path.parent / st["scene"]).resolve()),
            "seeds": list(quick.get("seeds", [1])) if q else list(st.get("seeds", [1, 2, 3])),
            "deposit": list(quick.get("deposit", [])) if q else [],
            "consolidation": list(quick.get("consolidation", st.get("consolidation", []))) if q
            else list(st.get("consolidation", [])),
            "variants": {k: {"title": v.get("title", k), "set": list(v.get("set", [])),
                             "deposit": list(v.get("deposit", []))} for k, v in raw["variants"].items()}}


def records_path(study: dict) -> Path:
    return REPO / "docs" / ("consolidation-runs.json" if study["scale"] == "full" else "consolidation-quick/runs.json")


def deposit_overrides(study: dict, variant: str, seed: int) -> list[str]:
    return study["deposit"] + study["variants"][variant]["deposit"] + [f"insertion.seed={seed}"]


def point_overrides(study: dict, variant: str, seed: int) -> list[str]:
    return deposit_overrides(study, variant, seed) + study["consolidation"] + study["variants"][variant]["set"]


def deposit_dir(study: dict, variant: str, seed: int) -> Path:
    # the rate and tolerance variants share the baseline's deposit; a stiffness variant has its own
    tag = "-".join(s.replace("=", "").replace(".", "") for s in study["variants"][variant]["deposit"]) or "base"
    return REPO / "runs" / study["name"] / f"deposit-{tag}" / f"s{seed}"


def point_dir(study: dict, variant: str, seed: int) -> Path:
    return REPO / "runs" / study["name"] / variant / f"s{seed}"


def point_digest(scene) -> str:
    """The digest of the deck `sievepack consolidate` renders for this scene (starting from its restart)."""
    plan = deck_plan(scene)
    plan["start"] = START_FILE
    return deck_digest(render_deck(plan))


def row_of(metrics: dict) -> dict:
    """What the study keeps of a consolidated point: its top level and the consolidation's cost."""
    cons = metrics["consolidation"]
    top = cons["levels"][-1]
    return {"void_ratio": top.get("void_ratio"), "void_ratio_specimen": top.get("void_ratio_specimen"),
            "k0": top.get("k0"), "porosity_bulk": top.get("porosity_bulk"),
            "stable": all(lv.get("stable") for lv in cons["levels"]),
            "levels_wall_s": sum(lv.get("wall_s") or 0.0 for lv in cons["levels"]),
            "levels_steps": sum(lv.get("steps") or 0 for lv in cons["levels"]),
            "stress_agreement_zz": top.get("stress_agreement_zz"), "inertial_number": top.get("inertial_number"),
            "overlap_mean": (top.get("overlap_over_radius") or {}).get("mean")}


def valid(rec: dict | None, scene) -> bool:
    return bool(rec) and same_physics(rec["scene"], scene) and rec.get("deck_sha256") == point_digest(scene)


class Study:
    """Runs the points not yet recorded, two deposits never made twice, records as each point finishes."""

    def __init__(self, study: dict):
        self.study = study
        self.path = records_path(study)
        self.records = records.read(self.path)
        self.lock = threading.Lock()
        self.deposit_locks: dict[Path, threading.Lock] = {}

    def _deposit(self, variant: str, seed: int) -> Path:
        out = deposit_dir(self.study, variant, seed)
        with self.lock:
            lock = self.deposit_locks.setdefault(out, threading.Lock())
        with lock:
            m = run_or_reuse(self.study["scene"], deposit_overrides(self.study, variant, seed), out, plots=False,
                             label=f"deposit {out.parent.name} s{seed}")
        if not m.get("stable"):
            raise SievepackError(f"{out}: the deposit did not settle ({m.get('failed') or m.get('problem')})")
        return out

    def point(self, variant: str, seed: int) -> dict:
        key = f"{variant}/s{seed}"
        scene = load_scene(self.study["scene"], point_overrides(self.study, variant, seed))
        if valid(self.records.get(key), scene):
            return self.records[key]
        out = point_dir(self.study, variant, seed)
        done = complete_point(out)
        if not (done and made_from(out, scene) and (out / "in.deposit").exists()
                and deck_digest((out / "in.deposit").read_text()) == point_digest(scene)):
            source = self._deposit(variant, seed)
            overrides = self.study["consolidation"] + self.study["variants"][variant]["set"]
            done = consolidate_run(source, overrides, out, force=out.exists(), progress=False, plots=False)
        rec = {"scene": "\n".join(ln for ln in (out / "scene.resolved.toml").read_text().splitlines()
                                  if not ln.startswith("#")),
               "deck_sha256": deck_digest((out / "in.deposit").read_text()),
               "recorded": (out / "metrics.json").stat().st_mtime, "row": row_of(done)}
        with self.lock:
            self.records[key] = rec
            records.write(self.path, self.records)
        return rec


def run(study: dict, jobs: int = 1) -> dict:
    s = Study(study)
    tasks = [(v, seed) for seed in study["seeds"] for v in study["variants"]]
    with ThreadPoolExecutor(max_workers=max(1, jobs)) as pool:
        futures = {pool.submit(s.point, v, seed): (v, seed) for v, seed in tasks}
        for f in as_completed(futures):
            v, seed = futures[f]
            try:
                f.result()
                print(f"consolidation study: {v} s{seed} recorded", file=sys.stderr)
            except USER_ERRORS as exc:
                print(f"consolidation study: {v} s{seed} failed: {exc}", file=sys.stderr)
    return s.records


def paired(records_: dict, study: dict, variant: str, key: str) -> dict:
    """The variant's difference from the baseline of the same seed: mean, 95 % half-width (t), seeds."""
    diffs = []
    for seed in study["seeds"]:
        a, b = records_.get(f"{variant}/s{seed}"), records_.get(f"baseline/s{seed}")
        if a and b and a["row"].get(key) is not None and b["row"].get(key) is not None:
            diffs.append(a["row"][key] - b["row"][key])
    if not diffs:
        return {"seeds": 0, "mean": None, "half_width": None}
    half = T95.get(len(diffs), 2.0) * statistics.stdev(diffs) / math.sqrt(len(diffs)) if len(diffs) > 1 else None
    return {"seeds": len(diffs), "mean": statistics.fmean(diffs), "half_width": half}


def cost_ratio(records_: dict, study: dict, variant: str) -> float | None:
    """The median over seeds of the variant's consolidation wall time over its seed's baseline's."""
    ratios = []
    for seed in study["seeds"]:
        a, b = records_.get(f"{variant}/s{seed}"), records_.get(f"baseline/s{seed}")
        if a and b and b["row"]["levels_wall_s"] > 0:
            ratios.append(a["row"]["levels_wall_s"] / b["row"]["levels_wall_s"])
    return statistics.median(ratios) if ratios else None


def _pm(d: dict, digits: int) -> str:
    if d["mean"] is None:
        return "not run"
    return f"{d['mean']:+.{digits}f}" + (f" +- {d['half_width']:.{digits}f}" if d["half_width"] is not None else "")


def report(study: dict, records_: dict) -> str:
    base = [records_.get(f"baseline/s{s}") for s in study["seeds"]]
    base = [b["row"] for b in base if b]
    lines = ["# What consolidation's choices cost and trade", "",
             f"Written by `python -m sievepack.studies.consolidation{' --scale quick' if study['scale'] == 'quick' else ''}` "
             "from studies/consolidation.toml and its records (docs/consolidation-runs.json); do not edit by hand. "
             "Each variant against the baseline of the same seed at the top level, mean difference +- its 95 % "
             "half-width (Student's t over the seeds). Cost: the median over seeds of the consolidation's wall "
             "time (its levels, not the deposit) over the baseline's; records made on one machine in one study "
             "run compare, others are marked by their dates. Definitions: docs/metrics.md, Consolidation.", ""]
    if base:
        lines += [f"Baseline ({len(base)} seeds): e (core) {statistics.fmean(r['void_ratio'] for r in base):.4f}, "
                  f"e (whole specimen) {statistics.fmean(r['void_ratio_specimen'] for r in base):.4f}, "
                  f"K0 {statistics.fmean(r['k0'] for r in base):.3f}, consolidation "
                  f"{statistics.fmean(r['levels_wall_s'] for r in base):.1f} s of wall time, "
                  f"{statistics.fmean(r['levels_steps'] for r in base):.0f} steps.", ""]
    lines += ["| variant | seeds | " + " | ".join(label for _, label, _ in QUANTITIES) + " | cost | all levels reached |",
              "|---|---|" + "---|" * len(QUANTITIES) + "---|---|"]
    for name, v in study["variants"].items():
        if name == "baseline":
            continue
        cells = [paired(records_, study, name, key) for key, _, _ in QUANTITIES]
        rows = [records_.get(f"{name}/s{s}") for s in study["seeds"]]
        reached = [r["row"]["stable"] for r in rows if r]
        cost = cost_ratio(records_, study, name)
        lines.append(f"| {v['title']} | {cells[0]['seeds']} | " + " | ".join(_pm(c, d) for c, (_, _, d) in
                                                                          zip(cells, QUANTITIES))
                     + f" | {'-' if cost is None else f'{cost:.2f}x'} | {sum(reached)}/{len(reached)} |")
    dates = sorted({time.strftime("%Y-%m-%d", time.gmtime(r["recorded"])) for r in records_.values()})
    lines += ["", f"Records made on: {', '.join(dates) or '-'}."]
    return "\n".join(lines) + "\n"


def trades(study: dict, records_: dict) -> dict:
    """docs/consolidation-trades.json: each variant's measured differences, for the run report."""
    return {name: {"title": v["title"], **{key: paired(records_, study, name, key) for key, _, _ in QUANTITIES},
                   "cost": cost_ratio(records_, study, name)}
            for name, v in study["variants"].items() if name != "baseline"}


def main(argv: list[str] | None = None) -> int:
    p = argparse.ArgumentParser(prog="python -m sievepack.studies.consolidation", description=__doc__.splitlines()[0])
    p.add_argument("--scale", choices=["full", "quick"], default="full")
    p.add_argument("--jobs", type=int, default=1)
    p.add_argument("--report", action="store_true", help="only write the page from the records there are")
    args = p.parse_args(argv)
    try:
        study = load(scale=args.scale)
        recs = records.read(records_path(study)) if args.report else run(study, args.jobs)
    except USER_ERRORS as exc:
        print(f"sievepack: error: {exc}", file=sys.stderr)
        return 2
    out = records_path(study).parent
    page = out / "consolidation-accuracy.md"
    page.write_text(report(study, recs))
    (out / "consolidation-trades.json").write_text(json.dumps(trades(study, recs), indent=1) + "\n")
    print(f"wrote {page}")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())

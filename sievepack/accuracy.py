"""`make study-accuracy`: what each speed knob costs in fidelity, one knob at a time from a base scene.

For every point and seed: wall time, steps, particle-steps per second, porosity (Eq. 15),
core porosity, mean coordination and, for graded soils, the worst mass-passing error against
the target table. Errors are against the sweep's most accurate point; the seed spread (half the
range over seeds) says which errors are noise. Results: docs/accuracy.md, docs/accuracy.csv and
one Pareto plot (error against wall time) per metric. Runs already finished are reused.
"""
from __future__ import annotations

import csv
import json
import sys
from pathlib import Path

import numpy as np

from sievepack.errors import USER_ERRORS
from sievepack.study import run_or_reuse
from sievepack.scene import REPO

BASE = REPO / "scenes" / "accuracy-base.toml"
GRADED = REPO / "scenes" / "table2-demo.toml"
SEEDS = (1, 2)

# sweep name -> (scene, key, values, the most accurate value, extra overrides, ranks per value)
SWEEPS = {
    "dt_fraction": (BASE, "time.dt_fraction", [0.01, 0.02, 0.05, 0.1, 0.2, 0.5], 0.01, ["time.force=true"]),
    "stiffness_scale": (BASE, "material.stiffness_scale", [0.1, 0.3, 1.0, 3.0, 10.0], 10.0, []),
    "stability_ratio": (BASE, "stop.stability_ratio", [0.05, 0.01, 0.001], 0.001, []),
    "check_every": (BASE, "stop.check_every", [250, 1000, 4000], 250, []),
    "count": (BASE, "particles.count", [300, 1000, 3000], 3000, []),
    "classes": (GRADED, "gsd.classes", [4, 8, 14, 24], 24, ["gsd.tolerance=100", "particles.count=400"]),
    "np": (BASE, "np", [1, 2], 1, []),
}
METRICS = ("porosity_paper", "porosity_core", "coordination_mean", "grading_error_pp")


def _grading_error(m: dict) -> float | None:
    g = m.get("gsd", {})
    if "target" not in g:
        return None
    target = [s["passing_mass"] for s in g["target"]["sieves"]]
    got = [s["passing_mass"] for s in g["achieved"]["sieves"]]
    return float(np.max(np.abs(np.array(target) - np.array(got))))


def _any_metrics(point_dir: Path) -> dict | None:
    f = point_dir / "metrics.json"
    return json.loads(f.read_text()) if f.exists() else None


def run_point(sweep: str, scene, key: str, value, extra: list[str], seed: int) -> dict:
    out = REPO / "runs" / "accuracy" / f"{sweep}-{value}-s{seed}"
    overrides = extra + [f"insertion.seed={seed}"] + ([] if key == "np" else [f"{key}={value}"])
    m = run_or_reuse(scene, overrides, out, int(value) if key == "np" else 1, reuse=_any_metrics)
    if m.get("failed"):
        return {"sweep": sweep, "value": value, "seed": seed, "failed": m["failed"], "stable": False,
                **{k: None for k in ("wall_s", "steps", "particle_steps_per_s", "dt") + METRICS}}
    return {"sweep": sweep, "value": value, "seed": seed, "wall_s": m["wall_s"], "steps": m["steps"],
            "particle_steps_per_s": m["particle_steps_per_s"], "stable": m["stable"],
            "porosity_paper": m["porosity_paper"], "porosity_core": m.get("porosity_core"),
            "coordination_mean": m["coordination_mean"], "grading_error_pp": _grading_error(m),
            "dt": m["dt"]}


def summarise(rows: list[dict]) -> list[dict]:
    """Mean over seeds per point, seed spread, and errors against the sweep's reference point."""
    out = []
    for sweep, (_, _, values, ref, _) in SWEEPS.items():
        pts = {v: [r for r in rows if r["sweep"] == sweep and r["value"] == v] for v in values}
        def mean(v, k):
            xs = [r[k] for r in pts[v] if r.get(k) is not None]
            return float(np.mean(xs)) if xs else None
        def spread(v, k):
            xs = [r[k] for r in pts[v] if r.get(k) is not None]
            return float((max(xs) - min(xs)) / 2) if len(xs) > 1 else None
        for v in values:
            row = {"sweep": sweep, "value": v, "reference": v == ref, "wall_s": mean(v, "wall_s"),
                   "steps": mean(v, "steps"), "particle_steps_per_s": mean(v, "particle_steps_per_s"),
                   "stable": all(r["stable"] for r in pts[v]),
                   "failed": "; ".join(r["failed"] for r in pts[v] if r.get("failed"))}
            for k in METRICS:
                row[k] = mean(v, k)
                row[k + "_spread"] = spread(v, k)
                ref_mean = mean(ref, k)
                row[k + "_error"] = abs(row[k] - ref_mean) if row[k] is not None and ref_mean is not None else None
            out.append(row)
    return out


def _fmt(x, spec=".3f"):
    return "" if x is None else format(x, spec)


def write_report(summary: list[dict], docs: Path) -> None:
    docs.mkdir(exist_ok=True)
    with open(docs / "accuracy.csv", "w", newline="") as fh:
        w = csv.DictWriter(fh, fieldnames=list(summary[0].keys()))
        w.writeheader()
        w.writerows(summary)
    import os
    import platform
    import time

    lines = ["# What accuracy costs in time", "",
             f"Measured {time.strftime('%Y-%m-%d')} on {platform.node()} ({os.cpu_count()} cores, "
             f"{platform.machine()}, LIGGGHTS 3.8 from Debian), one run at a time; wall times are per run.", "",
             "`make study-accuracy` (sievepack/accuracy.py). Each sweep changes one knob from its base scene "
             "(`scenes/accuracy-base.toml`: 1000 mono spheres r = 1 cm; the `classes` sweep uses "
             "`scenes/table2-demo.toml` with 400 spheres). Values are means over seeds "
             f"{', '.join(map(str, SEEDS))}; +- is the seed spread (half the range). The error is the distance "
             "of the mean from the sweep's reference point (marked *); an error below the spread is noise.", ""]
    for sweep in SWEEPS:
        rows = [r for r in summary if r["sweep"] == sweep]
        lines += [f"## {sweep} ({SWEEPS[sweep][1]})", "",
                  "| value | wall (s) | steps | particle-steps/s | porosity (Eq. 15) | error | coordination | error | grading error (pp) | stable |",
                  "|---|---|---|---|---|---|---|---|---|---|"]
        for r in rows:
            lines.append("| {}{} | {} | {} | {} | {} +- {} | {} | {} +- {} | {} | {} | {} |".format(
                r["value"], " *" if r["reference"] else "", _fmt(r["wall_s"], ".1f"), _fmt(r["steps"], ".0f"),
                _fmt(r["particle_steps_per_s"], ".3g"), _fmt(r["porosity_paper"]), _fmt(r["porosity_paper_spread"]),
                _fmt(r["porosity_paper_error"]), _fmt(r["coordination_mean"], ".2f"),
                _fmt(r["coordination_mean_spread"], ".2f"), _fmt(r["coordination_mean_error"], ".2f"),
                _fmt(r["grading_error_pp"], ".1f"), "yes" if r["stable"] else "NO"))
            if r["failed"]:
                lines.append(f"|  | failed: {r['failed'][:300]} |||||||||")
        lines.append("")
    (docs / "accuracy.md").write_text("\n".join(lines) + "\n")
    _pareto_plots(summary, docs)


def _pareto_plots(summary, docs: Path) -> None:
    import matplotlib
    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    for metric, label in (("porosity_paper", "porosity error"), ("coordination_mean", "coordination error"),
                          ("grading_error_pp", "grading error (pp)")):
        fig, ax = plt.subplots(figsize=(6.5, 4.5))
        for i, sweep in enumerate(SWEEPS):
            rows = [r for r in summary if r["sweep"] == sweep and r[metric + "_error"] is not None
                    and r["wall_s"] is not None]
            if not rows:
                continue
            xs = [r["wall_s"] for r in rows]
            ys = [max(r[metric + "_error"], 1e-6) for r in rows]
            ax.plot(xs, ys, "o-", color=f"C{i}", label=sweep)
            for r, x, y in zip(rows, xs, ys):
                ax.annotate(str(r["value"]), (x, y), fontsize=7, xytext=(3, 3), textcoords="offset points")
        ax.set_xscale("log")
        ax.set_yscale("log")
        ax.set_xlabel("wall time per run (s)")
        ax.set_ylabel(label + " vs the sweep's reference\n(reference points sit on the 1e-6 floor)")
        ax.grid(True, which="both", alpha=0.3)
        ax.legend(fontsize=7)
        fig.tight_layout()
        fig.savefig(docs / f"accuracy-{metric}.png", dpi=110)
        plt.close(fig)


def main() -> int:
    total = sum(len(v[2]) for v in SWEEPS.values()) * len(SEEDS)
    print(f"study-accuracy: {total} runs (reused when already in runs/accuracy/)")
    from tqdm import tqdm

    rows = []
    try:
        with tqdm(total=total, unit="run") as bar:
            for sweep, (scene, key, values, _, extra) in SWEEPS.items():
                for v in values:
                    for seed in SEEDS:
                        rows.append(run_point(sweep, scene, key, v, extra, seed))
                        bar.update()
    except USER_ERRORS as exc:
        print(f"sievepack: error: {exc}", file=sys.stderr)
        return 2
    write_report(summarise(rows), REPO / "docs")
    print(f"wrote {REPO / 'docs' / 'accuracy.md'}, accuracy.csv and accuracy-*.png")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())

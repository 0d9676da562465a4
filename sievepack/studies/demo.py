"""`make demo`: Table 2 converted and plotted, then deposited (as an upscaled model) and measured.

Re-running keeps finished results: a demo run that is already complete is reported, not redone.
"""
from __future__ import annotations

import json
import os
import sys

from gsd.table import load_table
from postproc.analyze import analyze_run
from postproc.report import headline
from sievepack.plan import THROUGHPUT_GUESS, deck_plan, plan_cost
from sievepack.errors import USER_ERRORS
from sievepack.gsd_commands import format_convert, gsd_convert, gsd_plot
from sievepack.runner import made_from, run_scene
from sievepack.scene import REPO, load_scene
from sievepack.trades import measured_trades

TABLE = REPO / "data" / "table2.csv"
SCENE = REPO / "scenes" / "table2-demo.toml"
RANKS = max(1, min(2, os.cpu_count() or 1))  # the demo is sized for a 2-core machine


def width_line(measured: dict | None) -> str | None:
    """How the demo's narrow cell reads against a wider one, as the accuracy study measured it (None unmeasured)."""
    w = ((measured or {}).get("trades", {}).get("cell width") or {}).get("lammps")
    pb = (w or {}).get("porosity_bulk")
    if not pb or pb.get("interval_95") is None:
        return None
    line = (f"this cell is 2.1 d_max wide: on {w['seeds']} seeds each it reads the core {pb['difference']:+.3f} +- "
            f"{pb['interval_95']:.3f} (95 %) against a 4.1 d_max cell")
    wider = (((measured or {}).get("trades", {}).get("cell width 6.2") or {}).get("lammps") or {})
    pw = wider.get("porosity_bulk")
    if not pw or pw.get("interval_95") is None or abs(pw["difference"]) > pw["interval_95"]:
        return line + (", so the bulk of Table 2 is denser than this headline by at least that (docs/studies.md, "
                       "The narrow period loosens the core)")
    # the 4.1 d_max cell reads as a 6.2 d_max one: the width's effect has run out by 4.1
    return line + (f", and that one as a 6.2 d_max cell ({pw['difference']:+.3f} +- {pw['interval_95']:.3f}, "
                   f"{wider['seeds']} seeds), so this protocol's bulk porosity of Table 2 is about "
                   f"{pb['difference']:.3f} under this headline (docs/studies.md, The narrow period loosens the core)")


def main() -> int:
    try:
        table = load_table(TABLE)
        print(format_convert(gsd_convert(table, "paper")))
        out = REPO / "runs" / "demo"
        out.mkdir(parents=True, exist_ok=True)
        plot = out / "table2-grading.png"
        print(f"grading plot: {plot if plot.exists() else gsd_plot(table, plot)}")  # the same table, so kept
        run_dir = REPO / "runs" / "table2-demo"
        metrics_file = run_dir / "metrics.json"
        if (metrics_file.exists() and json.loads(metrics_file.read_text()).get("stable")
                and made_from(run_dir, load_scene(SCENE))):
            print(f"the demo specimen is already there, from the same scene (remove {run_dir} to redo it)")
            metrics = json.loads(metrics_file.read_text())
            # a specimen measured before its report, or before the like specimen's seed scatter, is measured again
            if not (run_dir / "report.md").exists() or "porosity_bulk_seed_scatter" not in metrics:
                metrics = analyze_run(run_dir, trades=measured_trades())
        else:
            plan = deck_plan(load_scene(SCENE))
            print(f"depositing {plan['n']} spheres: about {plan_cost(plan) / THROUGHPUT_GUESS / 60:.0f} min of solver "
                  f"time at {THROUGHPUT_GUESS:.0e} particle-steps/s (docs/benchmarks.md, The demo)")
            metrics = run_scene(SCENE, [], out=run_dir, force=run_dir.exists(), np_ranks=RANKS)
        print(headline(metrics))
        narrow = width_line(measured_trades())
        if narrow:
            print(narrow)
        print(f"results: {run_dir} (metrics.json, plots/, paraview.vtk, specimen.data for your next simulation)")
        print(f"report: {run_dir / 'report.md'}")
        if not metrics["stable"]:
            print(f"sievepack: error: {metrics['problem']}", file=sys.stderr)
            return 3
        return 0
    except USER_ERRORS as exc:
        print(f"sievepack: error: {exc}", file=sys.stderr)
        return 2


if __name__ == "__main__":
    raise SystemExit(main())

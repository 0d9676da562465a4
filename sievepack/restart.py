"""Runs that start from a finished run's specimen: `sievepack consolidate RUN_DIR`.

The new run directory holds a copy of the old run's specimen.restart (start.restart), a deck that reads
it and goes straight to the consolidation stages (templates/common/base.lmp.j2 with ``start``), the
old run's scene with the new [consolidation] keys (scene.resolved.toml), and its own results. The old
run directory is only read.
"""
from __future__ import annotations

import json
from pathlib import Path

from sievepack.consolidation import consolidation_plan
from sievepack.deck import render_deck, resolved_toml
from sievepack.errors import SievepackError
from sievepack.runner import run_plan
from sievepack.scene import load_scene

START_FILE = "start.restart"


def _finished(run_dir: Path) -> dict:
    """The old run's plan, after checking it is a finished, stable sievepack run with a specimen."""
    if not run_dir.is_dir():
        raise SievepackError(f"{run_dir}: not a run directory")
    for name in ("plan.json", "scene.resolved.toml", "specimen.restart", "metrics.json"):
        if not (run_dir / name).exists():
            raise SievepackError(f"{run_dir}: no {name}, so not a finished sievepack run (consolidate needs a "
                                 f"run's specimen, its plan and its metrics)")
    try:
        plan = json.loads((run_dir / "plan.json").read_text())
        metrics = json.loads((run_dir / "metrics.json").read_text())
    except ValueError as exc:
        raise SievepackError(f"{run_dir}: plan.json or metrics.json is not valid JSON ({exc}); the run is damaged") from None
    if not metrics.get("stable"):
        raise SievepackError(f"{run_dir}: the run did not reach its stop (stable is false in metrics.json); "
                             f"consolidate a stable specimen")
    if plan.get("engine") != "lammps":
        raise SievepackError(f"{run_dir}: a {plan.get('engine')} run; consolidation runs on LAMMPS only, so make the "
                             f"specimen with engine.name = 'lammps'")
    return plan


def consolidate_run(run_dir, overrides: list[str], out, np_ranks: int = 1, force: bool = False,
                    launcher: str | None = None, progress=True, plots: bool = True) -> dict:
    """Consolidate a finished run's specimen into the new run directory ``out``; returns its metrics."""
    run_dir, out = Path(run_dir), Path(out)
    if out.resolve() == run_dir.resolve():
        raise SievepackError(f"--out {out}: the run being consolidated; write into a new run directory")
    old = _finished(run_dir)
    # the resolved scene names its sieve table relative to the scene file it came from; the plan has it resolved
    table = old.get("sizes", {}).get("source")
    pinned = [f"gsd.table={json.dumps(str(table))}"] if table and Path(str(table)).is_file() else []
    scene = load_scene(run_dir / "scene.resolved.toml", pinned + list(overrides))
    if scene["consolidation"]["mode"] == "off":
        raise SievepackError("sievepack consolidate needs the levels: --set consolidation.mode=oedometric (or "
                             "isotropic) --set 'consolidation.stresses=[50e3, 100e3]'")
    plan = dict(old)
    plan["consolidation"] = consolidation_plan(scene, old["sizes"]["radii"], old["sizes"]["number_fractions"],
                                               old["youngs_effective"], old["periodic"])
    plan["start"] = START_FILE
    plan["source"] = f"{run_dir} (its specimen)"
    files = {"in.deposit": render_deck(plan), "plan.json": json.dumps(plan, indent=2),
             "scene.resolved.toml": resolved_toml(scene)}
    return run_plan(scene, plan, files, out, np_ranks, force, launcher, progress, plots=plots,
                    copies={START_FILE: run_dir / "specimen.restart"},
                    manifest_extra={"consolidated_from": str(run_dir.resolve())})

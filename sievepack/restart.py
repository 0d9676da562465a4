"""Runs that start from a restart file: `sievepack consolidate RUN_DIR` (a finished run's specimen, into a new run
directory) and `sievepack run --resume RUN_DIR` (a stopped run, from its last checkpoint, in its own directory).

For consolidate, the new run directory holds a copy of the old run's specimen.restart (start.restart), a deck that reads
it and goes straight to the consolidation stages (templates/common/base.lmp.j2 with ``start``), the
old run's scene with the new [consolidation] keys (scene.resolved.toml), and its own results. The old
run directory is only read.
"""
from __future__ import annotations

import json
import re
import sys
import time
from datetime import datetime, timezone
from pathlib import Path

from sievepack.consolidation import consolidation_plan
from sievepack.deck import deck_digest, render_deck, resolved_toml
from postproc.logparse import CHECKPOINT_RE, parse_log, run_output_text
from sievepack.engines import ENGINES
from sievepack.errors import USER_ERRORS, SievepackError
from sievepack.runner import complete_point, conclude, launch_solver, made_from, run_lock, run_plan, run_scene, running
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
                                               old["youngs_effective"], old["periodic"], old["n"])
    plan["start"] = START_FILE
    plan["source"] = f"{run_dir} (its specimen)"
    files = {"in.deposit": render_deck(plan), "plan.json": json.dumps(plan, indent=2),
             "scene.resolved.toml": resolved_toml(scene)}
    return run_plan(scene, plan, files, out, np_ranks, force, launcher, progress, plots=plots,
                    copies={START_FILE: run_dir / "specimen.restart"},
                    manifest_extra={"consolidated_from": str(run_dir.resolve())})


CHECKPOINT_FILE_RE = re.compile(r"^checkpoint-(\d+)-([a-z_]+)-(\d+)\.restart$")


def last_checkpoint(run_dir: Path) -> dict | None:
    """The latest whole checkpoint on disk: a consolidation level's saved specimen when any level was saved (the
    levels come after the deposition), else the deposition's checkpoint of the highest step. Read from the files'
    names and levels/NN/saved.txt (step and lid height), not the solver's output, which a killed solver may not
    have flushed."""
    levels = []
    for saved in sorted((run_dir / "levels").glob("*/saved.txt")):
        restart = saved.parent / "specimen.restart"
        try:
            step, lid = saved.read_text().split()[:2]
            levels.append((int(saved.parent.name), int(float(step)), float(lid), restart))
        except (OSError, ValueError):
            continue
    levels = [lv for lv in levels if lv[3].is_file()]
    if levels:
        index, step, lid, restart = max(levels)
        return {"step": step, "phase": "consolidation", "index": index, "lid_z": lid,
                "file": str(restart.relative_to(run_dir))}
    found = []
    for path in run_dir.glob("checkpoint-*.restart"):
        if m := CHECKPOINT_FILE_RE.match(path.name):
            found.append((int(m.group(1)), m.group(2), int(m.group(3)), path.name))
    if not found:
        return None
    step, phase, index, name = max(found)
    return {"step": step, "phase": phase, "index": index, "file": name}


def _cut(run_dir: Path, outputs: list[str], step: int) -> tuple[str, int]:
    """Where the run's output stops being the one resumed: the checkpoint's marker line if the solver flushed it,
    else the last line that reports a step at or before it; the output and the number of lines kept."""
    for name in reversed(outputs):
        path = run_dir / name
        if not path.exists():
            continue
        lines = path.read_text(errors="replace").splitlines()
        keep = 0
        for k, line in enumerate(lines, start=1):
            text = line.strip()
            if (m := CHECKPOINT_RE.match(text)) and int(m.group(1)) == step:
                return name, k
            first = text.split(maxsplit=1)[0] if text else ""
            at = STEP_RE.search(text) if text.startswith("SIEVEPACK") else None
            reported = int(at.group(1)) if at else (int(first) if first.isdigit() else None)
            if reported is not None and reported <= step:
                keep = k
        if keep:
            return name, keep
    return outputs[0], 0


STEP_RE = re.compile(r"\bstep (\d+)")
WHERE = {"batches": "after batch {index}", "landing": "after the last batch landed",
         "settling": "after {index} S_c checks", "settling_restored": "after {index} S_c checks with the friction restored",
         "consolidation": "after consolidation level {index}"}


def resume_run(run_dir, np_ranks: int = 1, launcher: str | None = None, progress=True, plots: bool = True) -> dict:
    """Go on with a stopped run from its last checkpoint, in its own directory; returns its metrics."""
    run_dir = Path(run_dir)
    if not run_dir.is_dir():
        raise SievepackError(f"{run_dir}: not a run directory")
    for name in ("plan.json", "manifest.json", "scene.resolved.toml", "in.deposit", "stdout.txt"):
        if not (run_dir / name).exists():
            raise SievepackError(f"{run_dir}: no {name}, so not a sievepack run that was started; nothing to resume")
    if (run_dir / "metrics.json").exists():
        raise SievepackError(f"{run_dir}: the run finished (it has metrics.json); nothing to resume")
    try:
        plan = json.loads((run_dir / "plan.json").read_text())
        manifest = json.loads((run_dir / "manifest.json").read_text())
    except ValueError as exc:
        raise SievepackError(f"{run_dir}: plan.json or manifest.json is not valid JSON ({exc}); the run is damaged") from None
    if plan.get("engine") not in ENGINES or "n_batches" not in plan:
        raise SievepackError(f"{run_dir}: its plan.json is not a sievepack plan; nothing to resume")
    if deck_digest(render_deck(plan)) != deck_digest((run_dir / "in.deposit").read_text()):
        raise SievepackError(f"{run_dir}: its in.deposit is not the deck this sievepack renders from its plan.json (edited, "
                             f"or made by another version); a resume would not continue the same run: run it again with --force")
    with running(run_dir):  # refused at once while the run is still going
        return _resume(run_dir, plan, manifest, np_ranks, launcher, progress, plots)


def _resume(run_dir: Path, plan: dict, manifest: dict, np_ranks: int, launcher, progress, plots) -> dict:
    point = last_checkpoint(run_dir)
    if point is not None:
        point["output"], point["line"] = _cut(run_dir, ["stdout.txt"] + [r["output"] for r in manifest.get("resumed") or []],
                                              point["step"])
    if point is None:
        raise SievepackError(f"{run_dir}: no checkpoint was written before the run stopped (output.checkpoint_minutes = "
                             f"0, or it stopped within the first interval); run it again with --force")
    where = WHERE.get(point["phase"], point["phase"]).format(index=point["index"])
    plan = {**plan, "resume": {"file": point["file"], "phase": point["phase"], "index": point["index"],
                                "step": point["step"], "where": where, "lid_z": point.get("lid_z")}}
    k = len(manifest.get("resumed") or []) + 1
    deck, output = f"in.resume-{k}", f"stdout.resume-{k}.txt"
    engine = ENGINES[plan["engine"]]
    (run_dir / deck).write_text(render_deck(plan))
    (run_dir / "STOP").unlink(missing_ok=True)  # the stop a cluster asked for is the one being resumed from
    cmd = engine.command(np_ranks, launcher, deck=deck, log=f"log.resume-{k}.{engine.log.split('.')[-1]}")
    manifest.setdefault("resumed", []).append({
        "output": output, "deck": deck, "from_output": point["output"], "from_line": point["line"],
        "from_step": point["step"], "from_file": point["file"], "where": where, "np": np_ranks,
        "started": datetime.now(timezone.utc).isoformat(timespec="seconds")})
    (run_dir / "manifest.json").write_text(json.dumps(manifest, indent=2, default=str))
    print(f"sievepack: resuming {run_dir} from {point['file']} (step {point['step']}, {where})")
    t0 = time.perf_counter()
    with engine.session() as env:
        launched = launch_solver(cmd, run_dir, plan, progress, env, output=output)
    wall = time.perf_counter() - t0
    summary = parse_log(run_output_text(run_dir))  # the whole run, each part cut where the next went on
    summary.returncode, summary.cpu_s = launched.returncode, launched.cpu_s
    summary.level_wall_s = launched.level_wall_s
    if launched.level_wall_s:
        manifest.setdefault("level_wall_s", {}).update(launched.level_wall_s)
    manifest["resumed"][-1].update({"finished": datetime.now(timezone.utc).isoformat(timespec="seconds"),
                                    "wall_s": wall})
    total = (manifest.get("wall_s") or 0.0) + sum(r.get("wall_s") or 0.0 for r in manifest["resumed"])
    (run_dir / "manifest.json").write_text(json.dumps(manifest, indent=2, default=str))
    return conclude(run_dir, plan, summary, total, True, {"solver_ranks": np_ranks, "resumed": len(manifest["resumed"])},
                    plots)


def run_or_reuse(scene, overrides: list[str], out: Path, np_ranks: int = 1, reuse=complete_point,
                 progress=False, label: str = "", plots: bool = True) -> dict:
    """The metrics of one run: reused when ``reuse(out)`` finds them for the same scene, resumed from its last
    checkpoint when it stopped on the way (Ctrl-C, a killed solver, a reboot: a study's point or a calibration
    cell goes on where it was), else run.

    A failure is a result too (a study's point, a calibration cell). A finished run made from a
    different scene (a study or scene file edited since) is redone, its directory kept aside.
    """
    with run_lock(out):
        done = reuse(out)
        try:
            wanted = load_scene(scene, overrides)
            if done and made_from(out, wanted):
                return done
            if not (out / "metrics.json").exists() and made_from(out, wanted) and last_checkpoint(out) is not None:
                try:
                    return resume_run(out, np_ranks=np_ranks, progress=progress, plots=plots)
                except SievepackError as exc:  # not resumable after all (an edited deck, ...): made again
                    print(f"sievepack: {out}: not resumed ({exc}); running it again", file=sys.stderr)
            return run_scene(scene, overrides, out=out, np_ranks=np_ranks, force=out.exists(), progress=progress,
                             label=label, plots=plots)
        except USER_ERRORS as exc:
            return {"stable": False, "failed": str(exc)}

"""Slurm: batch scripts that run rendered decks where they are submitted, and the verdict on what ran.

A script (templates/slurm/*.sh.j2, each extending base.sh.j2) puts the solvers sievepack installed
first on PATH and LD_LIBRARY_PATH (or runs the user's `--module` line), launches each engine the
way its MPI needs (`Engine.cluster_launcher`), checks that the allocation has the ranks the deck
asked for, and after the run that the solver itself saw them (its "MPI processor grid" line): a
deck run as copies of a serial run, or on fewer processes, fails loudly. Each run directory then
holds MARKER, "START END STATUS [REASON]" (END is "-" while it runs, so a task killed without a
chance to write is told apart from one not yet started). `conclude_cluster_run` turns that
directory into what `sievepack run` writes.
"""
from __future__ import annotations

import json
import shlex
import sys
import subprocess
import time
from pathlib import Path

from postproc.logparse import parse_log
from sievepack.deck import write_deck
from sievepack.engines import ENGINES
from sievepack.errors import USER_ERRORS, SievepackError
from sievepack.plan import THROUGHPUT_GUESS, deck_plan, plan_cost
from sievepack.runner import conclude, prepare_run_dir, run_dir_for
from sievepack.scene import load_scene
from sievepack.templating import render

MARKER = "cluster-run.txt"


def solver_paths() -> dict[str, str]:
    """PATH and LD_LIBRARY_PATH entries, joined, that put every engine sievepack installed first."""
    paths: dict[str, list[str]] = {}
    for e in ENGINES.values():
        for var, d in e.solver_paths().items():
            if d not in paths.setdefault(var, []):
                paths[var].append(d)
    return {var: ":".join(ds) for var, ds in paths.items()}


def time_limit(seconds: float) -> str:
    """A Slurm --time of three times the estimate, plus ten minutes, as HH:MM:00."""
    limit = int(3 * seconds + 600)
    return f"{limit // 3600:02d}:{limit % 3600 // 60:02d}:00"


def check_ranks(np_ranks: int, nodes: int | None) -> None:
    if np_ranks < 1:
        raise SievepackError(f"--np must be at least 1, got {np_ranks}")
    if nodes is not None and not 1 <= nodes <= np_ranks:
        raise SievepackError(f"--nodes must be within 1..--np ({np_ranks}), got {nodes}")


def script(template: str, np_ranks: int, nodes: int | None, module: str | None, **context) -> str:
    """A batch script from templates/slurm/TEMPLATE (which extends base.sh.j2)."""
    if module is not None and ("\n" in module or not module.strip()):
        raise SievepackError(f"--module {module!r}: one shell line, e.g. 'module load lammps/2024'")
    solvers = ", ".join(f"{e.title} as `{e.executable_name}`" for e in ENGINES.values())
    return render(f"slurm/{template}", np=np_ranks, nodes=nodes, module=module, paths=solver_paths(),
                  solvers=solvers, **context)


# seconds before its time limit a run's job is warned (SIGUSR1): the deck then writes a checkpoint at its next
# pause between runs (a batch, a check: seconds) and stops, and the job requeues itself to resume
TIME_LIMIT_WARNING_S = 120


def resume_command(engine, np_ranks: int) -> list[str]:
    """How a requeued job resumes its run: this sievepack, on the job's ranks with the engine's cluster launcher."""
    return [sys.executable, "-m", "sievepack.cli", "run", "--resume", ".", "--np", str(np_ranks), "--quiet",
            "--no-plots", "--launcher", " ".join(engine.cluster_launcher(np_ranks))]


def launch(engine, np_ranks: int) -> str:
    """The command a task runs a deck with: the engine's launcher, then its solver."""
    return " ".join(shlex.quote(a) for a in engine.cluster_launcher(np_ranks) + [engine.executable_name])


def emit_run(scene_path=None, overrides=None, out=None, np_ranks: int = 1, nodes: int | None = None,
             module: str | None = None, force: bool = False) -> Path:
    """Render one run for a cluster: its directory as `sievepack run` makes it, and RUN_DIR/run.sbatch."""
    check_ranks(np_ranks, nodes)
    scene = load_scene(scene_path, overrides)
    plan = deck_plan(scene)
    engine = ENGINES[plan["engine"]]
    run_dir = prepare_run_dir(run_dir_for(scene, out), force)
    write_deck(run_dir, scene, plan)
    write_manifest(run_dir, scene, engine, np_ranks)
    text = script("run.sh.j2", np_ranks, nodes, module, name=scene.name, log=engine.log,
                  launch=launch(engine, np_ranks), time=time_limit(plan_cost(plan) / THROUGHPUT_GUESS / np_ranks),
                  run_dir=run_dir, checkpoints=bool(plan["checkpoint_s"]), warn_s=TIME_LIMIT_WARNING_S,
                  resume=" ".join(shlex.quote(a) for a in resume_command(engine, np_ranks)))
    target = run_dir / "run.sbatch"
    target.write_text(text)
    return target


def write_manifest(run_dir: Path, scene, engine, np_ranks: int) -> None:
    manifest = {"engine": engine.name, "solver": f"{engine.executable_name} on the cluster", "np": np_ranks,
                "command": engine.cluster_launcher(np_ranks) + [engine.executable_name, "-in", "in.deposit", "-log",
                                                                 engine.log, "-echo", "none"],
                "scene_source": scene.source, "scene": scene.values, "seed": scene["insertion"]["seed"],
                "host": "slurm"}
    (run_dir / "manifest.json").write_text(json.dumps(manifest, indent=2, default=str))


def read_marker(run_dir: Path) -> dict | None:
    """MARKER as {start, end, status, reason}; None when the task never started."""
    f = run_dir / MARKER
    if not f.exists():
        return None
    parts = f.read_text().split(maxsplit=3)
    if len(parts) < 3:
        raise SievepackError(f"{f}: not START END STATUS [REASON]; the task's script was not sievepack's")
    start, end, status = parts[:3]
    return {"start": float(start), "end": None if end == "-" else float(end), "status": status,
            "reason": parts[3].strip() if len(parts) > 3 else ""}


def conclude_cluster_run(run_dir: Path) -> dict | None:
    """What `sievepack run` would have written for a deck a cluster ran (metrics.json too); a failed task
    gives {"stable": False, "failed": REASON}; None when it has not started."""
    run_dir = Path(run_dir)
    try:
        marker = read_marker(run_dir)
    except (ValueError, SievepackError) as exc:
        return {"stable": False, "failed": str(exc)}
    if marker is None:
        return None
    if marker["end"] is None:
        return {"stable": False, "failed": f"{run_dir}: started and never finished (killed without warning, or still "
                                           f"running; see slurm-*.out)"}
    if marker["status"] != "0" and marker["reason"]:
        return {"stable": False, "failed": f"{run_dir}: {marker['reason']} (exit {marker['status']}; outputs kept)"}
    try:
        summary = parse_log((run_dir / "stdout.txt").read_text(errors="replace"))
        summary.returncode = int(marker["status"])
        plan = json.loads((run_dir / "plan.json").read_text())
        return conclude(run_dir, plan, summary, marker["end"] - marker["start"])
    except (ValueError, FileNotFoundError) as exc:
        return {"stable": False, "failed": f"{run_dir}: cannot read the cluster's outputs ({exc})"}
    except USER_ERRORS as exc:
        return {"stable": False, "failed": str(exc)}



def submit(script: Path, *options: str) -> str:
    """sbatch SCRIPT from its own directory (extra sbatch options first); the job id."""
    out = subprocess.run(["sbatch", "--parsable", *options, script.name], cwd=script.parent, capture_output=True,
                         text=True)
    if out.returncode != 0:
        raise SievepackError(f"{script}: sbatch refused it ({out.stderr.strip()[-300:]})")
    return out.stdout.strip().split(";")[0]


def wait_for(job: str, limit_s: float) -> bool:
    """Wait until a job has left the queue; False (the job cancelled) after limit_s seconds."""
    deadline = time.monotonic() + limit_s
    while time.monotonic() < deadline:
        q = subprocess.run(["squeue", "-h", "-j", job], capture_output=True, text=True)
        if q.returncode == 0 and not q.stdout.strip():
            return True
        time.sleep(1)
    subprocess.run(["scancel", job])
    return False

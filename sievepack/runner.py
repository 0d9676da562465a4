"""Launching the solver (LIGGGHTS or LAMMPS) on a rendered deck, following its progress, and judging the outcome.

A run directory holds: in.deposit (the deck), scene.resolved.toml, plan.json, manifest.json
(scene, seeds, versions, command, times), log.liggghts or log.lammps and stdout.txt (what the solver
printed), the specimen (atoms.dump, contacts.dump, specimen.data, specimen.restart) and
metrics.json. Failures keep every partial output and raise SievepackError saying why.
"""
from __future__ import annotations

import fcntl
import json
import os
import platform
import shutil
import signal
import subprocess
import sys
import threading
import time
from contextlib import contextmanager
from datetime import datetime, timezone
from pathlib import Path

from sievepack import __version__

from postproc.analyze import analyze_run
from sievepack.deck import deck_files, resolved_toml, write_files
from sievepack.engines import ENGINES
from sievepack.errors import Interrupted, SievepackError
from sievepack.plan import deck_plan, grading_warning
from sievepack.progress import RunProgress
from postproc.logparse import LogSummary, parse_log
from sievepack.cells import known_limits
from sievepack.scene import SCHEMA, Scene, load_scene, tomllib, work_dir
from sievepack.trades import measured_trades

# Keys that change neither the deck's physics nor its outputs: the run's name, and the threshold of a
# check made before the run (a run made under another impact limit is the same run).
# what names or judges a run without changing its deck; a [target] run's physics is the deposition friction it chose
NOT_PHYSICS = {("scene", "name"), ("insertion", "impact_limit"), ("output", "checkpoint_minutes")} | {("target", k) for k in SCHEMA["target"]}


def made_from(run_dir: Path, scene) -> bool:
    """Whether the run in ``run_dir`` was made from ``scene``: its resolved scene has the same values.

    A key the run's sievepack did not know yet counts as the same when the scene leaves it at
    its default, so adding an option does not make every finished run look stale. The scene's
    name only names the run directory, so a run of the same physics under another name counts too
    (the count study's N = 5000 point is the batch study's 2 % point); so does one made under another
    insertion.impact_limit (NOT_PHYSICS).
    """
    done = run_dir / "scene.resolved.toml"
    return done.exists() and same_physics(done.read_text(), scene)


def _rolling_spring_idle(values: dict) -> bool:
    """LAMMPS' rolling spring and dashpot keys shape nothing without rolling resistance or on LIGGGHTS
    (whose epsd2 sets its own spring and has no dashpot)."""
    def get(section, key):
        return values.get(section, {}).get(key, SCHEMA[section][key][0])
    return not get("material", "rolling_friction") or get("engine", "name") == "liggghts"


# Keys a run's other keys leave idle: a run of either value is the same run (so a new default of such
# a key keeps every run and record it does not touch).
IDLE_WHEN = {("material", "rolling_stiffness"): _rolling_spring_idle,
             ("material", "rolling_damping"): _rolling_spring_idle}


def _idle(values: dict, section: str, key: str) -> bool:
    idle = IDLE_WHEN.get((section, key))
    return idle is not None and idle(values)


def same_physics(resolved: str, scene) -> bool:
    """Whether a run whose resolved scene is the TOML text ``resolved`` is a run of ``scene`` (see made_from)."""
    old, new = tomllib.loads(resolved), tomllib.loads(resolved_toml(scene))
    for section, keys in new.items():
        for key, value in keys.items():
            if (section, key) in NOT_PHYSICS or (_idle(old, section, key) and _idle(new, section, key)):
                continue
            if key in old.get(section, {}):
                if old[section][key] != value:
                    return False
            elif value != SCHEMA.get(section, {}).get(key, (None,))[0]:
                return False
    return all(key in new.get(section, {}) for section, keys in old.items() for key in keys
               if (section, key) not in NOT_PHYSICS and not (_idle(old, section, key) and _idle(new, section, key)))


def keep_aside(path: Path, label: str | None = None) -> Path | None:
    """Rename an existing file or directory to NAME.LABEL[-K] (by default NAME.replaced-DATE[-K]), so that
    nothing is ever overwritten; the new path, or None when there was nothing to keep."""
    if not path.exists():
        return None
    stem = f"{path.name}.{label or 'replaced-' + datetime.now().strftime('%Y%m%d-%H%M%S')}"
    target, k = path.with_name(stem), 1
    while target.exists():  # two replacements within one second, or an attempt kept by an earlier run
        k += 1
        target = path.with_name(f"{stem}-{k}")
    try:
        path.rename(target)
    except OSError as exc:
        raise SievepackError(f"{path}: cannot keep it aside as {target.name} ({exc.strerror})") from None
    return target


def run_dir_for(scene: Scene, out=None) -> Path:
    """The run directory: --out, else runs/NAME."""
    return Path(out) if out else work_dir() / "runs" / scene.name


def check_free(out: Path, force: bool) -> None:
    """Refuse an existing run directory unless --force (which keeps it aside)."""
    if out.exists() and not force:
        raise SievepackError(f"{out}: a run directory exists already; choose --out or pass --force "
                             f"(the old one is then renamed, not deleted)")


def prepare_run_dir(out: Path, force: bool) -> Path:
    """Create the run directory; an existing one is kept aside (renamed), never deleted."""
    check_free(out, force)
    keep_aside(out)
    try:
        out.mkdir(parents=True)
    except OSError as exc:
        raise SievepackError(f"{out}: cannot create the run directory ({exc.strerror})") from None
    return out


def run_scene(scene_path=None, overrides=None, out=None, np_ranks: int = 1, force: bool = False,
              launcher: str | None = None, progress=True, analyze: bool = True,
              extra: dict | None = None, label: str = "", plots: bool = True) -> dict:
    """Render, run, judge and measure one scene; returns the contents of metrics.json (``extra``, what
    the caller knows of the run, e.g. its `target` request, merged in before the analysis).
    ``progress``: True (bars on a terminal, else a line per phase), False (nothing) or a RunProgress
    mode; ``label`` heads each progress line (a calibration cell among others); ``plots``: False for a
    run nobody looks at picture by picture (a calibration or limits cell), which saves 1.5-2 s of drawing."""
    scene = load_scene(scene_path, overrides)
    plan = deck_plan(scene)
    warning = grading_warning(plan)
    if warning:
        print(f"sievepack: warning: {scene.source}: {warning}", file=sys.stderr)
    return run_plan(scene, plan, deck_files(scene, plan), run_dir_for(scene, out), np_ranks, force, launcher,
                    progress, analyze, extra, label, plots)


def run_plan(scene: Scene, plan: dict, files: dict, run_dir: Path, np_ranks: int = 1, force: bool = False,
             launcher: str | None = None, progress=True, analyze: bool = True, extra: dict | None = None,
             label: str = "", plots: bool = True, copies: dict | None = None, manifest_extra: dict | None = None) -> dict:
    """Run a drawn deck (``files``: name -> text) in ``run_dir`` and conclude it; ``copies``: name -> a file to
    copy in beside them (a finished run's specimen to start from)."""
    engine = ENGINES[plan["engine"]]
    for w in (plan.get("consolidation") or {}).get("warnings", []):
        print(f"sievepack: warning: {scene.source}: {w}", file=sys.stderr)
    engine.executable()  # a missing solver is reported before anything is written
    if np_ranks < 1:
        raise SievepackError(f"--np must be at least 1, got {np_ranks}")
    cmd = engine.command(np_ranks, launcher)
    run_dir = prepare_run_dir(run_dir, force)
    try:
        write_files(run_dir, files)
        for name, source in (copies or {}).items():
            shutil.copyfile(source, run_dir / name)
    except OSError as exc:
        raise SievepackError(f"{run_dir}: cannot write the deck ({exc.strerror})") from None
    manifest = {**(manifest_extra or {}),
        "sievepack_version": __version__, "engine": engine.name, "solver": engine.version(), "command": cmd,
        "np": np_ranks,
        "scene_source": scene.source, "scene": scene.values, "seed": scene["insertion"]["seed"],
        "host": platform.node(), "started": datetime.now(timezone.utc).isoformat(timespec="seconds"),
    }
    (run_dir / "manifest.json").write_text(json.dumps(manifest, indent=2, default=str))
    extra = {**(extra or {}), "solver_ranks": np_ranks}
    limits = known_limits(scene) if scene["material"]["e_min"] is None else None
    if limits:  # the method's own limits of this soil, for D_r when the scene gives no laboratory ones
        extra["dem_limits"] = limits
    t0 = time.perf_counter()
    with running(run_dir), engine.session() as env:
        summary = launch_solver(cmd, run_dir, plan, progress, env, label)
    wall = time.perf_counter() - t0
    manifest.update({"finished": datetime.now(timezone.utc).isoformat(timespec="seconds"), "wall_s": wall})
    if summary.level_wall_s:
        manifest["level_wall_s"] = summary.level_wall_s
    (run_dir / "manifest.json").write_text(json.dumps(manifest, indent=2, default=str))
    return conclude(run_dir, plan, summary, wall, analyze, extra, plots)


def conclude(run_dir: Path, plan: dict, summary: LogSummary, wall: float, analyze: bool = True,
             extra: dict | None = None, plots: bool = True) -> dict:
    """Judge a finished solver run and measure its specimen; writes and returns metrics.json.

    Shared by `sievepack run` and by `sievepack study --collect`, which concludes runs a
    cluster made from the same rendered decks.
    """
    result = judge(summary, plan, run_dir, wall)
    result.update(extra or {})
    if analyze:
        result.update(analyze_run(run_dir, json_out=None, plots=plots, base=result, trades=measured_trades()))
    (run_dir / "metrics.json").write_text(json.dumps(result, indent=2))
    return result


def launch_solver(cmd: list[str], run_dir: Path, plan: dict, progress, env: dict, label: str = "",
            output: str = "stdout.txt") -> LogSummary:
    """Run the solver in ``run_dir``, its output teed to ``output`` and shown by RunProgress. Ctrl-C stops
    the solver, notes where in manifest.json and raises Interrupted."""
    shown = RunProgress(plan, mode={True: "auto", False: "off"}.get(progress, progress), label=label)
    lines = []
    saved_at = {}  # level -> seconds from the start when the deck saved it ([consolidation])
    t0 = time.perf_counter()
    with open(run_dir / output, "w", buffering=1) as sink:  # line by line, so a user can follow it
        try:
            # a session of its own: the venv's lmp is a Python wrapper around the solver, and mpirun has its ranks,
            # so stopping the run means stopping the whole group (_stop), or the solver would run on, orphaned
            proc = subprocess.Popen(cmd, cwd=run_dir, stdout=subprocess.PIPE, stderr=subprocess.STDOUT,
                                    stdin=subprocess.DEVNULL, text=True, errors="replace", bufsize=1, env=env,
                                    start_new_session=True)
        except OSError as exc:
            shown.close()
            raise SievepackError(f"cannot start {' '.join(cmd)}: {exc}") from None
        previous = _on_sigterm()
        try:
            for line in proc.stdout:
                sink.write(line)
                lines.append(line)
                if line.startswith("SIEVEPACK LEVEL") and " SAVED " in line:
                    saved_at[int(line.split()[2])] = time.perf_counter() - t0
                shown.line(line)
            # reaped here rather than by proc.wait() for its resource use: the solver's CPU time (its
            # ranks and mpirun, all waited for) is what a run costs when others share the machine
            _, status, usage = os.wait4(proc.pid, 0)
            proc.returncode = os.waitstatus_to_exitcode(status)
        except KeyboardInterrupt:
            _stop(proc)
            shown.close()
            summary = parse_log("".join(lines))
            where = _where(summary, plan)
            _note_interrupt(run_dir, where)
            raise Interrupted(f"{run_dir}: interrupted {where}; the partial outputs are kept (the run did not "
                              f"finish, so it has no specimen): {_again(run_dir)}") from None
        finally:
            if previous is not None:
                signal.signal(signal.SIGTERM, previous)
    shown.close()
    summary = parse_log("".join(lines))
    summary.returncode = proc.returncode
    summary.cpu_s = usage.ru_utime + usage.ru_stime
    # each consolidation level's wall time: from the save before it to its own
    summary.level_wall_s = {str(k): saved_at[k] - saved_at[k - 1] for k in sorted(saved_at) if k - 1 in saved_at}
    return summary


def _on_sigterm():
    """In the main thread, a SIGTERM (a cluster cancelling the job, `kill`) stops the run as Ctrl-C does, so the
    solver's group is stopped with it; returns the handler it replaced (None elsewhere: signals reach only it)."""
    if threading.current_thread() is not threading.main_thread():
        return None

    def interrupt(signum, frame):
        raise KeyboardInterrupt
    return signal.signal(signal.SIGTERM, interrupt)


def _stop(proc: subprocess.Popen) -> None:
    """Stop the solver's whole process group: SIGTERM, then SIGKILL after 10 s."""
    for sig, wait in ((signal.SIGTERM, 10), (signal.SIGKILL, 10)):
        try:
            os.killpg(proc.pid, sig)
        except ProcessLookupError:
            return
        try:
            proc.wait(timeout=wait)
            return
        except subprocess.TimeoutExpired:
            continue


def _again(run_dir: Path) -> str:
    """How to go on with a run that stopped: resume from its last checkpoint, or run it again. Read from the files
    on disk (as `--resume` reads them), not the log, which a killed solver may not have flushed."""
    if any(run_dir.glob("checkpoint-*.restart")) or any(run_dir.glob("levels/*/saved.txt")):
        return f"`sievepack run --resume {run_dir}` continues from its last checkpoint"
    return "it wrote no checkpoint, so run it again with --force"


def _where(summary: LogSummary, plan: dict) -> str:
    """Where a run stopped, from its log: the last step the solver reported and the phase it was in."""
    step = summary.history[-1][0] if summary.history else None
    if summary.batches_done < plan["n_batches"]:
        phase = f"in batch {summary.batches_done + 1} of {plan['n_batches']}"
    elif not summary.checks:
        phase = "while the last batch was landing"
    else:
        phase = f"while settling (S_c {summary.checks[-1][1]:.3g}, stop at {plan['stability_threshold']:g})"
    return (f"at step {step} " if step is not None else "") + phase


def _note_interrupt(run_dir: Path, where: str) -> None:
    f = run_dir / "manifest.json"
    try:
        manifest = json.loads(f.read_text())
    except (OSError, ValueError):
        return
    manifest["interrupted"] = {"at": datetime.now(timezone.utc).isoformat(timespec="seconds"), "where": where}
    f.write_text(json.dumps(manifest, indent=2, default=str))


def judge(s: LogSummary, plan: dict, run_dir: Path, wall: float) -> dict:
    """Turn the log summary into the run's verdict.

    A run that failed (solver error, NaN, lost or missing spheres) raises SievepackError; a
    run that ended unstable at max_steps is a result with ``stable`` false and a ``problem``.
    """
    where = f"{run_dir}"
    solver = ENGINES[plan["engine"]].title
    if s.errors:
        raise SievepackError(f"{where}: {solver} stopped with {s.errors[0]} (see stdout.txt; partial outputs kept)")
    if s.stopped:
        raise SievepackError(f"{where}: {solver} stopped at step {s.stopped} because the file STOP exists (a "
                             f"cluster's time limit); partial outputs kept: {_again(run_dir)}")
    if s.returncode != 0 or not s.ended:
        raise SievepackError(f"{where}: {solver} exited with status {s.returncode} before the end "
                             f"of the deck (see stdout.txt; partial outputs kept): {_again(run_dir)}")
    cap = plan.get("ins", {}).get("zbase_cap")
    if s.cap:
        b, top, waits = s.cap
        raise SievepackError(f"{where}: batch {b} of {plan['n_batches']} was not created: a sphere stayed at "
                             f"{top:.4g} m, above the tallest bed the domain holds ({cap:.4g} m), "
                             f"through {waits} waits; the bed is taller than expected: raise box.height (partial outputs kept)")
    if s.nan:
        raise SievepackError(f"{where}: NaN in the thermo output or S_c: the run blew up; lower the time step "
                             f"(time.dt_fraction) and check the scene")
    peak = max((h[2] for h in s.history), default=0)  # spheres in the domain at the fullest
    # Every sphere is created from the batch files, so a sphere short at the end left the domain.
    if s.lost_atoms or (s.final_atoms is not None and s.final_atoms < plan["n"]):
        raise SievepackError(f"{where}: {solver} lost atoms ({s.final_atoms} of {plan['n']} left): a sphere left "
                             f"the domain ({peak} were in it at the fullest). Either the run blew up (lower time.dt_fraction) "
                             f"or, in a wide grading, a coarse grain landing on a fine one pushed it through the "
                             f"floor or a wall (the overlap at impact grows as (r_coarse/r_fine)^1.5; lower the "
                             f"drop height or stiffen the grains) (partial outputs kept)")
    result = {
        "run_dir": str(run_dir), "n_particles": s.final_atoms, "n_requested": plan["n"], "steps": s.final_step,
        "wall_s": wall, "stable": bool(s.stable), "stability_ratio": s.final_sc,
        "stability_ratio_at_stop": s.checks[-1][1] if s.checks else None,
        "stability_threshold": plan["stability_threshold"], "stability_definition": plan["sc_definition"],
        "dt": plan["dt"], "dt_critical": plan["time_scales"]["critical_s"], "time_scales": plan["time_scales"],
        "timestep_warnings": s.timestep_warnings, "batches": s.batches_done, "phases": s.phases,
        "particle_steps_per_s": (s.final_atoms or 0) * (s.final_step or 0) / wall if wall > 0 else None,
        "solver_cpu_s": s.cpu_s,
        # above-bed release: waits for a sphere thrown above the tallest bed the domain holds, and their steps
        "release_waits": None if cap is None else len(s.waits),
        "release_wait_steps": None if cap is None else len(s.waits) * plan["ins"]["wait_steps"],
    }
    if not s.stable:
        result["problem"] = (f"not stable after {plan['max_steps']} steps (S_c = {s.final_sc:.3g} > "
                             f"{plan['stability_threshold']}); raise stop.max_steps or loosen stop.stability_ratio")
    return result


def complete_point(run_dir: Path) -> dict | None:
    """The metrics of a finished, stable run in ``run_dir`` that a study can use as it is, or None."""
    f = run_dir / "metrics.json"
    if not f.exists():
        return None
    m = json.loads(f.read_text())
    return m if m.get("stable") and "porosity_paper" in m else None


@contextmanager
def running(run_dir: Path):
    """Held while a solver runs in ``run_dir`` (a lock file in it), so that `--resume` can tell a run that stopped
    from one still going; raises SievepackError when another process holds it."""
    fh = open(run_dir / ".running.lock", "w")
    with fh:
        try:
            fcntl.flock(fh, fcntl.LOCK_EX | fcntl.LOCK_NB)
        except BlockingIOError:
            raise SievepackError(f"{run_dir}: a solver is running in it now (another sievepack holds it); wait for it, "
                                 f"or stop it first") from None
        try:
            yield
        finally:
            fcntl.flock(fh, fcntl.LOCK_UN)


@contextmanager
def run_lock(out: Path):
    """One process (or thread) at a time makes or reads the run in ``out``; the others wait for it and then reuse
    it: two targeted runs of one soil share their calibration cells (a lock file beside the run directory)."""
    try:
        out.parent.mkdir(parents=True, exist_ok=True)
        fh = open(out.parent / f".{out.name}.lock", "w")
    except OSError as exc:
        raise SievepackError(f"{out}: cannot lock the run directory ({exc.strerror})") from None
    with fh:
        fcntl.flock(fh, fcntl.LOCK_EX)
        try:
            yield
        finally:
            fcntl.flock(fh, fcntl.LOCK_UN)

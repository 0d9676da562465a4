"""The Slurm path on a real Slurm: a single-node cluster on this machine (tests/cluster/slurm-up.sh).

Studies and one big run are emitted, submitted with sbatch and collected as a cluster user would;
each point's own log must show the ranks asked for, and the results must equal a local run's of the
same decks. Skips, with the reason, where the cluster cannot be started (no root, no apt).
"""
import json
import re
import subprocess
import time
from pathlib import Path

import pytest

from conftest import SMALL_SCENE, two_size_cell
from sievepack import cluster
from sievepack.studies import study as S
from sievepack.cli import main
from sievepack.runner import run_scene

# one worker for the module under pytest-xdist: one Slurm started once, its 2 CPUs not shared by two workers
pytestmark = [pytest.mark.solver, pytest.mark.cluster, pytest.mark.xdist_group("slurm")]
UP = Path(__file__).with_name("slurm-up.sh")
WAIT_S = 300
# spheres enough for a stable bed in seconds; a study of two points (batch 25 and 50 %), one seed
POINT_SET = ["particles.count=120"]


DAEMONS = ("slurmd", "slurmctld", "munged")  # stopped in this order: the node, its controller, then their auth


def _running(name: str) -> bool:
    return subprocess.run(["pgrep", "-x", name], capture_output=True).returncode == 0


@pytest.fixture(scope="module")
def slurm():
    found = {name for name in DAEMONS if _running(name)}
    proc = subprocess.run(["bash", str(UP)], capture_output=True, text=True, timeout=600)
    try:
        if proc.returncode != 0:
            pytest.skip(f"no Slurm here: {(proc.stdout + proc.stderr).strip()[-300:]}")
        yield
    finally:
        # what the suite started it stops; a cluster that was up before it is left as it was
        for name in DAEMONS:
            if name not in found and _running(name):
                subprocess.run(["pkill", "-x", name], capture_output=True)
        for _ in range(50):
            if not any(name not in found and _running(name) for name in DAEMONS):
                break
            time.sleep(0.2)


def _study_file(tmp_path: Path, engine: str, name: str, values=(25, 50)) -> Path:
    f = tmp_path / f"{name}.toml"
    sets = ", ".join(f'"{s}"' for s in POINT_SET + [f"engine.name={engine}"])
    f.write_text(f'[study]\nname = "{name}"\nscene = "{SMALL_SCENE}"\nkey = "insertion.batch_percent"\n'
                 f'values = {list(values)}\nseeds = [1]\nset = [{sets}]\nmetrics = ["porosity_paper", "coordination_mean"]\n')
    return f


def _submit(script: Path, *extra: str) -> str:
    return cluster.submit(script, *extra)


def _wait(job: str) -> None:
    if not cluster.wait_for(job, WAIT_S):
        pytest.fail(f"Slurm job {job} did not finish within {WAIT_S} s")


def _ranks(log: Path) -> int:
    a, b, c = re.search(r"(\d+) by (\d+) by (\d+) MPI processor grid", log.read_text()).groups()
    return int(a) * int(b) * int(c)


@pytest.mark.parametrize("engine", ["lammps", "liggghts"])
@pytest.mark.parametrize("np_ranks", [1, 2])
def test_a_study_on_slurm_runs_each_point_on_the_ranks_asked_and_matches_a_local_run(
        slurm, engine, np_ranks, tmp_path, monkeypatch):
    monkeypatch.setattr(S, "study_dir", lambda st: tmp_path / st["name"])
    study = _study_file(tmp_path, engine, f"{engine}-np{np_ranks}", values=(50,))  # the other tests run two
    script = S.emit_slurm(study, np_ranks=np_ranks)
    _wait(_submit(script))
    rows = S.collect(study)["rows"]
    assert len(rows) == 1 and all(r["stable"] for r in rows), [r.get("failed") for r in rows]
    log_name = "log.lammps" if engine == "lammps" else "log.liggghts"
    point = script.parent / "50-s1"
    assert _ranks(point / log_name) == np_ranks
    local = run_scene(SMALL_SCENE, POINT_SET + [f"engine.name={engine}", "insertion.batch_percent=50",
                                                "insertion.seed=1", f"scene.name={engine}-np{np_ranks}"],
                      out=tmp_path / "local", np_ranks=np_ranks, progress=False, plots=False)
    remote = json.loads((point / "metrics.json").read_text())
    for key in ("n_particles", "steps", "stability_ratio", "h_ave_m", "coordination_mean"):
        assert remote[key] == pytest.approx(local[key], rel=1e-9), key


def test_failed_and_killed_tasks_are_reported_kept_and_emitted_again(slurm, tmp_path, monkeypatch):
    monkeypatch.setattr(S, "study_dir", lambda st: tmp_path / st["name"])
    study = _study_file(tmp_path, "lammps", "failures")
    script = S.emit_slurm(study)
    # point 25: the solver stops on a command it does not know; point 50: never stable, killed by scancel
    bad = script.parent / "25-s1" / "in.deposit"
    bad.write_text("fix nonsense all no/such/style\n" + bad.read_text())
    slow = script.parent / "50-s1" / "in.deposit"
    slow.write_text(re.sub(r'(?m)^if\s+"\$\{sc\} <= \S+', 'if              "${sc} <= -1', slow.read_text()))
    job = _submit(script)
    marker = script.parent / "50-s1" / cluster.MARKER
    deadline = time.monotonic() + WAIT_S
    while not (marker.exists() and "running" in marker.read_text()) and time.monotonic() < deadline:
        time.sleep(0.5)
    time.sleep(2)
    subprocess.run(["scancel", job], check=True)
    _wait(job)
    rows = {r["value"]: r for r in S.collect(study)["rows"]}
    assert not rows[25]["stable"] and "stopped with ERROR" in rows[25]["failed"]
    assert not rows[50]["stable"] and "killed by SIGTERM" in rows[50]["failed"]
    assert (script.parent / "25-s1" / "stdout.txt").exists()  # the failed point's outputs are kept
    again = S.emit_slurm(study)
    assert sorted(ln.split("\t")[0] for ln in (again.parent / "points.txt").read_text().splitlines()) == ["25-s1", "50-s1"]
    assert list(script.parent.glob("25-s1.replaced-*"))  # the failed run was set aside, not deleted


def test_a_task_with_fewer_ranks_or_serial_copies_fails_loudly(slurm, tmp_path, monkeypatch):
    monkeypatch.setattr(S, "study_dir", lambda st: tmp_path / st["name"])
    study = _study_file(tmp_path, "lammps", "ranks")
    script = S.emit_slurm(study, np_ranks=2)
    points = script.parent / "points.txt"
    # point 50 launched the way a cluster whose default MPI type is none would: two one-process copies
    lines = points.read_text().splitlines()
    lines[1] = lines[1].replace("srun --mpi=pmi2", "srun --mpi=none")
    points.write_text("\n".join(lines) + "\n")
    _wait(_submit(script))
    rows = {r["value"]: r for r in S.collect(study)["rows"]}
    assert rows[25]["stable"]
    assert not rows[50]["stable"] and "ran on 1 processes, the deck asks for 2" in rows[50]["failed"]
    # stopped when the solver printed its grid, long before the deck's end: the allocation is not spent on copies
    assert "SIEVEPACK END" not in (script.parent / "50-s1" / "stdout.txt").read_text()
    # the whole array on one task while each deck asks for two: refused before the solver starts
    again = S.emit_slurm(study, np_ranks=2)
    _wait(_submit(again, "--ntasks=1"))
    rows = {r["value"]: r for r in S.collect(study)["rows"]}
    assert "the allocation has 1 tasks, the deck asks for 2 ranks" in rows[50]["failed"]


def test_one_run_on_slurm_is_analysed_as_a_local_run(slurm, tmp_path, capsys):
    out = tmp_path / "big"
    assert main(["run", str(SMALL_SCENE), "--emit", "slurm", "--np", "2", "--nodes", "1", "--out", str(out)]) == 0
    text = (out / "run.sbatch").read_text()
    assert "#SBATCH --ntasks=2" in text and "#SBATCH --nodes=1" in text and "srun --mpi=pmi2 -n 2 lmp" in text
    _wait(_submit(out / "run.sbatch"))
    assert main(["analyze", str(out), "--no-plots"]) == 0
    remote = json.loads((out / "metrics.json").read_text())
    local = run_scene(SMALL_SCENE, [], out=tmp_path / "local", np_ranks=2, progress=False, plots=False)
    assert remote["stable"] and _ranks(out / "log.lammps") == 2
    for key in ("n_particles", "steps", "h_ave_m", "coordination_mean", "stability_ratio"):
        assert remote[key] == pytest.approx(local[key], rel=1e-9), key


RESUMABLE = two_size_cell("requeued", 500, "batch_percent = 10\ninterval_steps = 6000\n[output]\ncheckpoint_minutes = 0.001\n")


def test_a_run_warned_of_its_time_limit_checkpoints_requeues_itself_and_resumes(slurm, tmp_path, capsys):
    # Slurm sends the time limit's warning (--signal=B:USR1@120) only at its own polling, up to a minute late; the
    # test sends the very signal itself, mid-run, with scancel, and checks what the script does with it
    scene = tmp_path / "requeued.toml"
    scene.write_text(RESUMABLE)
    out = tmp_path / "run"
    assert main(["run", str(scene), "--emit", "slurm", "--out", str(out)]) == 0
    text = (out / "run.sbatch").read_text()
    assert "#SBATCH --signal=B:USR1@120" in text and "#SBATCH --requeue" in text and "--resume" in text
    job = _submit(out / "run.sbatch")
    deadline = time.monotonic() + WAIT_S
    while not list(out.glob("checkpoint-*-batches-*.restart")):
        assert time.monotonic() < deadline, "the job wrote no checkpoint"
        time.sleep(0.1)
    subprocess.run(["scancel", "--signal=USR1", "--batch", job], check=True)
    released = False
    while not (out / "metrics.json").exists():
        if not released and "requeued to resume" in "".join(p.read_text() for p in out.glob("slurm-*.out")):
            # Slurm holds a requeued job two minutes before it may start again; the test does not wait them out
            released = subprocess.run(["scontrol", "update", f"JobId={job}", "StartTime=now"],
                                      capture_output=True).returncode == 0  # requeued under the same id, it resumes and concludes the run
        assert time.monotonic() < deadline, "the requeued job did not finish the run"
        time.sleep(0.5)
    _wait(job)
    m = json.loads((out / "metrics.json").read_text())
    assert m["stable"] and m["n_particles"] == 500 and m["resumed"] == 1
    manifest = json.loads((out / "manifest.json").read_text())
    assert manifest["resumed"][0]["where"].startswith(("after batch", "after the last batch", "after "))
    log = "".join(p.read_text() for p in out.glob("slurm-*.out"))
    assert "requeued to resume" in log and "resuming" in log
    restarts = subprocess.run(["scontrol", "show", "job", job], capture_output=True, text=True).stdout
    assert "Restarts=1" in restarts

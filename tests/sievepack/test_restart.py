"""`sievepack run --resume`: a run whose solver is killed goes on from its last checkpoint to a specimen with every
sphere, as close to the uninterrupted run's as LAMMPS' restart files allow; what cannot be resumed is one line."""
import json
import os
import signal
import subprocess
import sys
import time

import pytest

from sievepack.cli import main
from sievepack.deck import deck_digest, render_deck
from sievepack.plan import deck_plan
from sievepack.scene import load_scene

from conftest import two_size_cell

# batches slow enough (6000 steps each) that a kill lands among them; a checkpoint at every pause (0.06 s)
SCENE = two_size_cell("resumable", 500, "batch_percent = 10\ninterval_steps = 6000\n[output]\ncheckpoint_minutes = 0.001\n")


def test_checkpoint_blocks_change_no_deck_digest(tmp_path):
    # a record made before checkpoints existed stays valid: the blocks are left out of the digest
    (tmp_path / "s.toml").write_text(SCENE)
    with_ckpt = render_deck(deck_plan(load_scene(tmp_path / "s.toml")))
    without = render_deck(deck_plan(load_scene(tmp_path / "s.toml", ["output.checkpoint_minutes=0"])))
    assert "write_restart   checkpoint" not in without and "write_restart checkpoint.tmp" in with_ckpt
    assert deck_digest(with_ckpt) == deck_digest(without)


def _lmp_children(pid):
    out = subprocess.run(["pgrep", "-P", str(pid)], capture_output=True, text=True).stdout.split()
    return [int(p) for p in out]


@pytest.mark.solver
def test_a_killed_solver_resumes_from_its_checkpoint_to_the_same_specimen(tmp_path, capsys):
    scene = tmp_path / "s.toml"
    scene.write_text(SCENE)
    assert main(["run", str(scene), "--out", str(tmp_path / "whole"), "--quiet", "--no-plots"]) == 0
    whole = json.loads((tmp_path / "whole" / "metrics.json").read_text())
    cut = tmp_path / "cut"
    proc = subprocess.Popen([sys.executable, "-m", "sievepack.cli", "run", str(scene), "--out", str(cut), "--quiet",
                             "--no-plots"], stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True)
    deadline = time.time() + 120
    while True:  # SIGKILL to the solver once it has written a checkpoint mid-batches (its output is buffered: the files)
        if list(cut.glob("checkpoint-*-batches-*.restart")):
            break
        assert time.time() < deadline and proc.poll() is None, "no checkpoint among the batches"
        time.sleep(0.02)
    # while it runs, a resume is refused: two solvers in one directory would write over each other
    assert main(["run", "--resume", str(cut), "--quiet"]) == 2
    assert "a solver is running in it now" in capsys.readouterr().err
    for child in _lmp_children(proc.pid):  # the solver's group: the venv's lmp wrapper and the solver it runs
        os.killpg(child, signal.SIGKILL)
    _, err = proc.communicate(timeout=60)
    assert proc.returncode == 2 and "--resume" in err and "Traceback" not in err
    assert not (cut / "metrics.json").exists()
    assert main(["run", "--resume", str(cut), "--quiet", "--no-plots"]) == 0
    assert "resuming" in capsys.readouterr().out
    resumed = json.loads((cut / "metrics.json").read_text())
    assert resumed["n_particles"] == whole["n_particles"] == 500 and resumed["stable"] and resumed["resumed"] == 1
    # the same deposition, not always the same trajectory: on a quiet machine a resume after a batch went on bit
    # for bit (3 of 3), but the checkpoints fall at moments of wall time, and under load the two runs part; so the
    # same statistics, within twice the seeds' scatter of this cell (five seeds read 0.372-0.408, std 0.015)
    assert abs(resumed["porosity_bulk"] - whole["porosity_bulk"]) < 0.03
    assert abs(resumed["coordination_mean"] - whole["coordination_mean"]) < 0.3
    manifest = json.loads((cut / "manifest.json").read_text())
    where = manifest["resumed"][0]["where"]
    assert where.startswith("after batch") and manifest["resumed"][0]["from_step"] < whole["steps"]
    # the resumed deck goes on with the next batch, not the first
    done = int(where.split()[-1])
    batches = [ln for ln in (cut / "stdout.resume-1.txt").read_text().splitlines() if ln.startswith("SIEVEPACK BATCH")]
    assert batches[0].startswith(f"SIEVEPACK BATCH {done + 1} OF ")
    # the whole history read once: the part the killed solver did after its checkpoint is left out
    from postproc.logparse import parse_log, run_output_text
    steps = [h[0] for h in parse_log(run_output_text(cut)).history]
    assert steps == sorted(steps)
    # a finished run is not resumed again
    assert main(["run", "--resume", str(cut)]) == 2
    assert "finished" in capsys.readouterr().err


def _killed_after_a_checkpoint(scene, cut):
    """`sievepack run` of ``scene`` into ``cut``, its solver killed once a checkpoint among the batches is on disk."""
    proc = subprocess.Popen([sys.executable, "-m", "sievepack.cli", "run", str(scene), "--out", str(cut), "--quiet",
                             "--no-plots"], stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True)
    deadline = time.time() + 120
    while not list(cut.glob("checkpoint-*-batches-*.restart")):
        assert time.time() < deadline and proc.poll() is None, "no checkpoint among the batches"
        time.sleep(0.02)
    for child in _lmp_children(proc.pid):
        os.killpg(child, signal.SIGKILL)
    proc.communicate(timeout=60)
    assert proc.returncode == 2 and not (cut / "metrics.json").exists()


@pytest.mark.solver
def test_a_study_point_cut_short_goes_on_from_its_checkpoint(tmp_path):
    # what studies and calibration cells call: a point killed on the way resumes, it is not made again
    from sievepack.restart import run_or_reuse

    scene = tmp_path / "s.toml"
    scene.write_text(SCENE)
    cut = tmp_path / "point"
    _killed_after_a_checkpoint(scene, cut)
    m = run_or_reuse(scene, [], cut, plots=False)
    assert m["stable"] and m["n_particles"] == 500
    manifest = json.loads((cut / "manifest.json").read_text())
    assert len(manifest["resumed"]) == 1 and not list(tmp_path.glob("point.replaced-*"))
    assert run_or_reuse(scene, [], cut)["wall_s"] == m["wall_s"]  # finished now: reused as it is


def test_what_cannot_be_resumed_is_one_line(tmp_path, capsys):
    (tmp_path / "empty").mkdir()
    assert main(["run", "--resume", str(tmp_path / "empty")]) == 2
    assert main(["run", "--resume", str(tmp_path / "nowhere")]) == 2
    assert main(["run", "--resume", str(tmp_path / "empty"), "--set", "particles.count=3"]) == 2
    err = capsys.readouterr().err.strip().splitlines()
    assert len(err) == 3 and all(e.startswith("sievepack: error:") for e in err)
    assert "not a sievepack run" in err[0] and "does not go with it" in err[2]

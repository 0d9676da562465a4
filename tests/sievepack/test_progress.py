"""What a run shows to the end, and what Ctrl-C leaves: the phases, the settling estimate, exit 130."""
import io
import json
import signal
import subprocess
import sys
import time

import pytest

from conftest import REPO, SMALL_SCENE
from sievepack.progress import RunProgress, settling_estimate

PLAN = {"n_batches": 2, "interval_steps": 1000, "fall_steps": 500, "stability_threshold": 0.01, "check_every": 100}


def test_the_settling_estimate_follows_log_sc_to_the_threshold():
    # S_c halves every 100 steps: from 0.04 it takes 200 more to reach 0.01
    checks = [(1000, 0.16), (1100, 0.08), (1200, 0.04)]
    assert settling_estimate(checks, 0.01) == 200
    assert settling_estimate(checks[:1], 0.01) is None  # one check: no slope yet
    assert settling_estimate([(1, 0.05), (2, 0.06)], 0.01) is None  # S_c not falling: no estimate


def test_off_a_terminal_each_phase_is_one_line():
    out = io.StringIO()
    shown = RunProgress(PLAN, mode="auto", label="cell", stream=out)
    log = ["SIEVEPACK BATCH 1 OF 2", "SIEVEPACK BATCH 2 OF 2", "2100 0.1 300 1.0 40 0.5",
           "SIEVEPACK CHECK step 2600 S_c 0.16", "SIEVEPACK CHECK step 2700 S_c 0.08",
           "SIEVEPACK CHECK step 2800 S_c 0.004", "SIEVEPACK STABLE"]
    for line in log:
        shown.line(line)
    shown.close()
    lines = out.getvalue().splitlines()
    assert lines[0].startswith("cell: batches done at step 2000")
    assert lines[1].startswith("cell: landing done at step 2500")  # one check interval before the first check
    assert any("settling: step 2600, S_c 0.16 (stop at 0.01)" in ln for ln in lines)
    assert lines[-1] == "cell: settling: S_c at or below 0.01 at step 2800"


def test_a_batch_that_waits_says_so_once_and_the_landing_counts_from_after_its_waits():
    out = io.StringIO()
    shown = RunProgress({**PLAN, "ins": {"wait_steps": 200}}, mode="lines", stream=out)
    for line in ["SIEVEPACK BATCH 1 OF 2", "SIEVEPACK WAIT batch 2 top 0.31", "SIEVEPACK WAIT batch 2 top 0.27",
                 "SIEVEPACK BATCH 2 OF 2"]:
        shown.line(line)
    shown.close()
    lines = out.getvalue().splitlines()
    assert lines[0] == "batch 2 waits for a sphere thrown up to 0.31 m to come down" and len(lines) == 2
    assert lines[1].startswith("batches done at step 2400")


def test_quiet_shows_nothing():
    out = io.StringIO()
    shown = RunProgress(PLAN, mode="off", stream=out)
    for line in ("SIEVEPACK BATCH 2 OF 2", "SIEVEPACK CHECK step 2600 S_c 0.16", "SIEVEPACK STABLE"):
        shown.line(line)
    shown.close()
    assert out.getvalue() == ""


@pytest.mark.solver
def test_ctrl_c_exits_130_and_analyze_says_the_run_did_not_finish(tmp_path):
    """A real run interrupted in its batches: exit 130 with where it stopped; analyze: one line, exit 2."""
    out = tmp_path / "cut"
    cmd = [sys.executable, "-m", "sievepack.cli", "run", str(SMALL_SCENE), "--out", str(out), "--quiet",
           "--set", "insertion.interval_steps=20000"]
    # SIGINT as a terminal's Ctrl-C delivers it: a suite started in the background of a non-interactive shell
    # inherits SIGINT ignored, and so would the run (which then finished and exited 0)
    proc = subprocess.Popen(cmd, cwd=REPO, stderr=subprocess.PIPE, text=True,
                            preexec_fn=lambda: signal.signal(signal.SIGINT, signal.SIG_DFL))
    deadline = time.time() + 60
    while time.time() < deadline and "SIEVEPACK BATCH 1" not in _text(out / "stdout.txt"):
        time.sleep(0.2)
    proc.send_signal(signal.SIGINT)
    err = proc.communicate(timeout=60)[1]
    assert proc.returncode == 130, err
    assert "interrupted at step" in err and "batch" in err and "Traceback" not in err
    assert json.loads((out / "manifest.json").read_text())["interrupted"]["where"].startswith("at step")
    done = subprocess.run([sys.executable, "-m", "sievepack.cli", "analyze", str(out)], cwd=REPO,
                          capture_output=True, text=True)
    assert done.returncode == 2 and "the run did not finish: interrupted at step" in done.stderr
    assert len(done.stderr.strip().splitlines()) == 1 and "no such file" not in done.stderr


def _text(path):
    try:
        return path.read_text()
    except OSError:
        return ""

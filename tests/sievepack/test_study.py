"""Studies end to end at quick scale: points run, reruns reuse them, the report sets ours beside the paper."""
import csv
import json

import pytest

from sievepack.errors import SievepackError
from sievepack.scene import REPO
from sievepack.studies import study as S


@pytest.mark.solver
@pytest.mark.xdist_group("quick-batch")  # with test_paper: one run of the quick study for both
def test_quick_batch_study_end_to_end(quick_batch, monkeypatch):
    runs, result = quick_batch
    monkeypatch.setattr(S, "study_dir", lambda st: runs / st["name"])
    out = runs / "study-batch"
    rows = list(csv.DictReader(open(out / "summary.csv")))
    assert len(rows) == 4 and all(r["stable"] == "True" for r in rows)
    assert {r["value"] for r in rows} == {"2", "20"}
    report = (out / "report.md").read_text()
    assert "porosity_paper" in report and "| 20 |" in report
    summary = {r["value"]: r for r in result["summary"]}
    if S.PAPER_RESULTS.exists():
        assert summary[20]["porosity_paper_paper"] == 0.443  # the paper's 20 % point
    # A rerun reuses every finished point: no solver run, same numbers.
    before = json.loads((out / "2-s1" / "metrics.json").read_text())["wall_s"]
    again = S.run_study(REPO / "studies" / "batch.toml", scale="quick", jobs=1, progress=False)
    assert json.loads((out / "2-s1" / "metrics.json").read_text())["wall_s"] == before
    assert [r["porosity_paper"] for r in again["rows"]] == [r["porosity_paper"] for r in result["rows"]]


def test_study_file_errors(tmp_path):
    bad = tmp_path / "s.toml"
    bad.write_text('[study]\nname = "x"\nkey = "insertion.batch_percent"\n')
    with pytest.raises(SievepackError, match=r"study\.values is required"):
        S.load_study(bad)
    bad.write_text('[study]\nname = "x"\nkey = "insertion.batch_pct"\nvalues = [1]\n')
    with pytest.raises(SievepackError, match=r"unknown key insertion\.batch_pct"):
        S.load_study(bad)


@pytest.mark.parametrize("name", ["batch", "count", "height", "ratio"])
def test_shipped_studies_validate_at_both_scales(name):
    for scale in ("full", "quick"):
        st = S.load_study(REPO / "studies" / f"{name}.toml", scale)
        assert st["values"] and st["seeds"]
    assert len(S.load_study(REPO / "studies" / f"{name}.toml", "full")["seeds"]) >= 3


@pytest.mark.solver
def test_slurm_array_script_runs_the_rendered_decks_and_collect_reports_them(tmp_path, monkeypatch):
    import os
    import re
    import subprocess

    # The height study runs on the default engine, LAMMPS from sievepack's venv: the script must find it
    # without the user's PATH (the batch and count studies name LAMMPS too).
    monkeypatch.setattr(S, "study_dir", lambda st: tmp_path / st["name"])
    script = S.emit_slurm(REPO / "studies" / "height.toml", scale="quick", np_ranks=1)
    text = script.read_text()
    assert subprocess.run(["bash", "-n", str(script)]).returncode == 0
    directives = dict(re.findall(r"^#SBATCH --([a-z-]+)=(\S+)$", text, re.M))
    points = (script.parent / "points.txt").read_text().split("\n")[:-1]
    assert directives["array"] == f"1-{len(points)}" and len(points) == 4
    assert re.fullmatch(r"\d\d:\d\d:00", directives["time"]) and directives["ntasks"] == "1"
    for line in points:
        point, log, command = line.split("\t")
        assert (script.parent / point / "in.deposit").exists() and log == "log.lammps"
        assert command == "srun --mpi=pmi2 -n 1 lmp"  # the wheel's MPICH is started through PMI-2
    assert re.search(r'^export PATH="[^"]*\.venv/bin', text, re.M) and "export LD_LIBRARY_PATH=" in text
    # Play the cluster: the same script per array task, with an srun that just runs its command.
    shim = tmp_path / "bin"
    shim.mkdir()
    # an srun that starts one process of the command after its own options
    (shim / "srun").write_text("#!/bin/sh\nwhile [ $# -gt 0 ]; do case \"$1\" in -n) shift 2;; -*) shift;; *) break;; esac; done\nexec \"$@\"\n")
    (shim / "srun").chmod(0o755)
    env = dict(os.environ, PATH=f"{shim}:/usr/bin:/bin", SLURM_SUBMIT_DIR=str(script.parent))  # no venv on PATH
    env.pop("LD_LIBRARY_PATH", None)
    for task in (1, 2, 3):  # the fourth task "has not run yet"
        subprocess.run(["bash", str(script)], env=dict(env, SLURM_ARRAY_TASK_ID=str(task)), check=True,
                       cwd=tmp_path)
    result = S.collect(REPO / "studies" / "height.toml", scale="quick")
    rows = result["rows"]
    assert sum(r["stable"] for r in rows) == 3
    assert [r for r in rows if not r["stable"]][0]["failed"].endswith("not run yet (no cluster-run.txt)")
    assert "| 0.3 |" in (script.parent / "report.md").read_text()
    # Emitting again renders only the point still to do.
    again = S.emit_slurm(REPO / "studies" / "height.toml", scale="quick")
    assert [ln.split("\t")[0] for ln in (again.parent / "points.txt").read_text().splitlines()] == ["0.6-s2"]
    assert list(script.parent.glob("study.sbatch.replaced-*"))


@pytest.mark.solver
def test_a_point_made_from_another_scene_is_redone_not_reused(tmp_path):
    small = REPO / "scenes" / "small.toml"
    first = S.run_or_reuse(small, [], tmp_path / "p", plots=False)
    assert S.run_or_reuse(small, [], tmp_path / "p")["wall_s"] == first["wall_s"]  # same scene: reused
    second = S.run_or_reuse(small, ["insertion.seed=2"], tmp_path / "p", plots=False)  # the study file changed since
    assert second["stable"] and second["wall_s"] != first["wall_s"]
    assert len(list(tmp_path.glob("p.replaced-*"))) == 1  # the old run is kept aside


def test_the_summary_table_holds_a_note_only_some_points_have(tmp_path):
    # A bed too shallow for a core box gives its point a porosity note the others lack; the table
    # written at the end of a study must hold both rather than fail after every run is done.
    st = S.load_study(REPO / "studies" / "ratio-n1000.toml", "full")
    rows = [{"value": 1, "seed": 1, "stable": True, "failed": None, "porosity_paper": 0.4},
            {"value": 2, "seed": 1, "stable": True, "failed": None, "porosity_paper": None,
             "porosity_paper_note": "not applicable: the bed has no core box"}]
    summary = S.summarise(st, rows)
    S.write_outputs(st, rows, summary, tmp_path)
    table = list(csv.DictReader(open(tmp_path / "summary.csv")))
    assert table[1]["porosity_paper_note"].startswith("not applicable") and table[0]["porosity_paper_note"] == ""


def test_a_metric_a_record_predates_is_said_so_not_called_undefined():
    # a record analysed before fabric_core existed has no such section; one of a thin bed has it, null
    old = {"fabric": {"anisotropy_horizontal": 0.02}}
    thin = {"fabric_core": {"anisotropy_horizontal": None, "note": "no core box: bed too thin"}}
    assert "analysed before `fabric_core` existed" in S.metric_note(old, "fabric_core.anisotropy_horizontal")
    assert S.metric_note(thin, "fabric_core.anisotropy_horizontal") == "no core box: bed too thin"
    assert S.metric_note(old, "fabric.anisotropy_horizontal") is None

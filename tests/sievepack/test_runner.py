"""The real solver: a small scene to S_c <= 0.01, the same deck by hand, and the failure paths."""
import json
import re
import shutil
import subprocess
from pathlib import Path

import numpy as np
import pytest

from conftest import REPO, SMALL_SCENE
from postproc.dumps import last_frame
from sievepack.cli import main
from sievepack.engines import ENGINES
from sievepack.errors import SievepackError
from sievepack.scene import SCHEMA
from postproc.logparse import parse_log
from sievepack.runner import judge, run_scene

pytestmark = pytest.mark.solver
DEFAULT_ENGINE = SCHEMA["engine"]["name"][0]


def test_small_scene_reaches_stability(small_run):
    out, result = small_run
    assert result["stable"] and result["stability_ratio"] <= 0.01
    assert result["n_particles"] == 300 == result["n_requested"]
    for name in ("in.deposit", "atoms.dump", "contacts.dump", "specimen.data", "specimen.restart",
                 "manifest.json", "metrics.json", ENGINES[DEFAULT_ENGINE].log, "scene.resolved.toml"):
        assert (out / name).exists(), name
    metrics = json.loads((out / "metrics.json").read_text())
    for key in ("n_particles", "steps", "wall_s", "stable", "stability_ratio", "dt", "porosity_paper"):
        assert key in metrics
    # the solver's own CPU time: most of the run's wall time on one rank, never much more of it
    assert metrics["solver_ranks"] == 1 and 0.05 * metrics["wall_s"] < metrics["solver_cpu_s"] < 1.1 * metrics["wall_s"] + 1


def test_recomputed_stability_ratio_matches_the_deck(small_run):
    _, result = small_run
    assert result["stability_ratio_recomputed"] == pytest.approx(result["stability_ratio"], rel=1e-6)


def test_dump_resolves_micrometre_overlaps(small_run):
    out, _ = small_run
    frame = last_frame(out / "atoms.dump")
    text = (out / "atoms.dump").read_text().splitlines()[9].split()
    assert len(text[2].split(".")[1]) >= 10  # x printed to at least 1e-10 m
    assert len(frame) == 300 and np.all(np.isfinite(frame.data))


def test_largest_overlap_small(small_run):
    out, _ = small_run
    from postproc.dumps import read_contacts
    c = read_contacts(out / "contacts.dump", last_frame(out / "atoms.dump"))
    assert c["delta"].max() < 0.05 * 0.01  # 5 % of the radius


def test_the_deck_run_by_hand_gives_the_same_specimen(small_run, tmp_path):
    out, result = small_run
    hand = tmp_path / "hand"
    hand.mkdir()
    shutil.copy(out / "in.deposit", hand / "in.deposit")
    shutil.copytree(out / "batches", hand / "batches")  # the deck creates each batch from these files
    engine = ENGINES[DEFAULT_ENGINE]
    with engine.session() as env:
        subprocess.run([engine.executable(), "-in", "in.deposit"], cwd=hand, env=env, check=True,
                       capture_output=True, timeout=300)
    a, b = last_frame(out / "atoms.dump"), last_frame(hand / "atoms.dump")
    assert len(a) == len(b) == result["n_particles"]
    from postproc.metrics import porosity_paper
    fp = ((0, 0.2), (0, 0.2))
    pa = porosity_paper(a["x"], a["y"], a["z"], a["radius"], fp)[0]
    pb = porosity_paper(b["x"], b["y"], b["z"], b["radius"], fp)[0]
    assert pa == pytest.approx(pb, abs=1e-9)


def test_refuses_to_overwrite_a_run(small_run):
    out, _ = small_run
    with pytest.raises(SievepackError, match="a run directory exists already"):
        run_scene(SMALL_SCENE, [], out=out, progress=False, plots=False)


def test_force_keeps_the_old_run_aside(tmp_path):
    out = tmp_path / "r"
    out.mkdir()
    (out / "precious.txt").write_text("keep")
    run_scene(SMALL_SCENE, ["particles.count=60", "insertion.batch_percent=50"], out=out, force=True, progress=False,
              plots=False)
    aside = [p for p in tmp_path.iterdir() if p.name.startswith("r.replaced-")]
    assert len(aside) == 1 and (aside[0] / "precious.txt").read_text() == "keep"


def test_never_stable_is_reported_with_exit_code_3(tmp_path, capsys):
    code = main(["run", str(SMALL_SCENE), "--out", str(tmp_path / "u"), "--quiet", "--no-plots",
                 "--set", "stop.stability_ratio=1e-9", "--set", "stop.max_steps=30000"])
    assert code == 3
    err = capsys.readouterr().err
    assert "not stable after 30000 steps" in err and "Traceback" not in err
    assert json.loads((tmp_path / "u" / "metrics.json").read_text())["stable"] is False
    # --no-plots: the report without its figures, and saying how to draw them
    assert not (tmp_path / "u" / "plots").exists() and "No figures" in (tmp_path / "u" / "report.md").read_text()


def test_one_dense_batch_is_inserted_whole(tmp_path):
    # Batches are drawn before the run, so even one batch of every sphere at solid fraction 0.2 arrives whole.
    result = run_scene(SMALL_SCENE, ["insertion.batch_percent=100", "insertion.volume_fraction=0.2"],
                       out=tmp_path / "s", progress=False, plots=False)
    assert result["n_particles"] == 300 and result["batches"] == 1


def test_a_batch_with_no_room_is_refused_before_anything_is_written(tmp_path, capsys):
    # Batches 50 steps apart pile up in the insertion region until the next one cannot be placed.
    code = main(["run", str(SMALL_SCENE), "--set", "insertion.interval_steps=50", "--out", str(tmp_path / "r"),
                 "--quiet"])
    err = capsys.readouterr().err
    assert code == 2 and "set insertion.interval_s >=" in err and "Traceback" not in err
    assert not (tmp_path / "r").exists()


def test_missing_spheres_fail_the_run(small_run, tmp_path):
    out, _ = small_run
    summary = parse_log((out / "stdout.txt").read_text())
    # The same real log judged against a request of more spheres than the solver ended with.
    with pytest.raises(SievepackError, match=r"lost atoms \(300 of 400 left\)"):
        judge(summary, {"engine": DEFAULT_ENGINE, "n": 400, "max_steps": 1, "stability_threshold": 0.01, "sc_definition": "mean", "dt": 1,
                        "time_scales": {"critical_s": 1}}, tmp_path, 1.0)


def test_a_bed_above_the_tallest_the_domain_holds_fails_the_run(small_run, tmp_path):
    out, _ = small_run
    # The real log with the marker an above-bed deck prints when a batch waited its last wait in vain.
    summary = parse_log((out / "stdout.txt").read_text() + "SIEVEPACK CAP batch 3 top 0.25 after 16 waits\n")
    assert summary.cap == (3, 0.25, 16)
    with pytest.raises(SievepackError, match=r"batch 3 of 5 was not created: a sphere stayed at 0\.25 m, above the "
                                             r"tallest bed the domain holds \(0\.2 m\), through 16 waits; .* raise box\.height"):
        judge(summary, {"engine": DEFAULT_ENGINE, "n": 300, "n_batches": 5, "ins": {"zbase_cap": 0.2}}, tmp_path, 1.0)


def test_an_exploding_time_step_is_caught(tmp_path):
    with pytest.raises(SievepackError, match=r"NaN|lost atoms|LIGGGHTS stopped|inserted"):
        run_scene(SMALL_SCENE, ["time.dt=2e-3", "time.force=true", "stop.max_steps=40000"],
                  out=tmp_path / "x", progress=False, plots=False)


def test_solver_error_lines_are_reported(tmp_path):
    deck = tmp_path / "in.bad"
    deck.write_text("units si\natom_style granular\nregion b block 0 1 0 1 0 1\ncreate_box 1 b\nfix nonsense all no/such/style\n")
    proc = subprocess.run(["liggghts", "-in", str(deck)], cwd=tmp_path, capture_output=True, text=True, errors="replace")
    summary = parse_log(proc.stdout + proc.stderr)
    summary.returncode = proc.returncode
    with pytest.raises(SievepackError, match=r"LIGGGHTS stopped with ERROR"):
        judge(summary, {"engine": "liggghts", "n": 1, "max_steps": 1, "stability_threshold": 0.01}, tmp_path, 0.1)


def test_missing_solver_is_explained(tmp_path, monkeypatch, capsys):
    monkeypatch.setenv("PATH", str(tmp_path))
    code = main(["run", str(SMALL_SCENE), "--set", "engine.name=liggghts", "--out", str(tmp_path / "m"), "--quiet"])
    assert code == 2
    assert "'liggghts' is not on PATH" in capsys.readouterr().err


def test_a_run_too_small_for_its_grading_warns_before_it_starts(tmp_path, monkeypatch, capsys):
    # No solver on PATH: the warning must come from the plan alone, before anything runs.
    monkeypatch.setenv("PATH", str(tmp_path))
    scene = REPO / "scenes" / "table2-demo.toml"
    code = main(["run", str(scene), "--set", "particles.count=300", "--set", "engine.name=liggghts",
                 "--out", str(tmp_path / "w"), "--quiet"])
    err = capsys.readouterr().err
    assert code == 2
    warning = next(line for line in err.splitlines() if "warning" in line)
    need = int(re.search(r"; (\d+) spheres would meet it", warning).group(1))
    assert "above gsd.tolerance = 5 pp" in warning and "min of solver time" in warning
    assert 300 < need < 3000  # gsd templates data/table2.csv --tolerance 5: 1484


def test_two_mpi_ranks(tmp_path):
    result = run_scene(SMALL_SCENE, [], out=tmp_path / "np2", np_ranks=2, progress=False, plots=False)
    assert result["stable"] and result["n_particles"] == 300
    manifest = json.loads((tmp_path / "np2" / "manifest.json").read_text())
    assert Path(manifest["command"][0]).name == "mpirun" and "2" in manifest["command"]
    # the solver itself says it ran on two processes, not two one-process copies of the deck
    assert re.search(r"Loop time of \S+ on 2 procs", (tmp_path / "np2" / ENGINES[DEFAULT_ENGINE].log).read_text())
    # its CPU time is the ranks' (mpirun alone would be a few per cent of the wall time)
    assert result["solver_ranks"] == 2 and result["solver_cpu_s"] > 0.3 * result["wall_s"]


def test_material_hooke_model_and_vtk_output(tmp_path):
    # LIGGGHTS' own: its material-based Hooke law and its VTK dump
    result = run_scene(SMALL_SCENE, ["engine.name=liggghts", "contact.model=hooke", "output.vtk=true"],
                       out=tmp_path / "h", progress=False, plots=False)
    assert result["stable"] and result["n_particles"] == 300
    # Branch-weighted normal forces: the deck uses the pair virial, analyze the contact dump.
    assert result["stability_ratio_recomputed"] == pytest.approx(result["stability_ratio"], rel=1e-4)
    vtk = (tmp_path / "h" / "specimen.vtk").read_text()
    assert "POINTS 300" in vtk


def test_stop_can_wait_for_every_sphere_to_touch_something(tmp_path):
    out = tmp_path / "a"
    result = run_scene(SMALL_SCENE, ["stop.all_in_contact=true"], out=tmp_path / "a", progress=False, plots=False)
    assert result["stable"] and result["spheres_without_contact"] == 0
    deck = (out / "in.deposit").read_text()
    assert '&& ${nfree} == 0" then "jump SELF stable"' in deck
    history = parse_log((out / "stdout.txt").read_text()).history
    assert history and len(history[-1]) == 6  # the history still parses with the extra column


def test_a_run_from_before_a_new_option_still_counts_as_the_same_scene(tmp_path):
    from sievepack.deck import resolved_toml
    from sievepack.runner import made_from
    from sievepack.scene import load_scene

    scene = load_scene(SMALL_SCENE)
    text = resolved_toml(scene)
    (tmp_path / "scene.resolved.toml").write_text(text.replace("all_in_contact = false\n", ""))
    assert made_from(tmp_path, scene)  # the option did not exist yet and is left at its default
    assert not made_from(tmp_path, load_scene(SMALL_SCENE, ["stop.all_in_contact=true"]))
    assert not made_from(tmp_path, load_scene(SMALL_SCENE, ["insertion.seed=9"]))
    assert made_from(tmp_path, load_scene(SMALL_SCENE, ["scene.name=renamed"]))  # a name is not physics


def test_a_rolling_default_changes_no_run_without_rolling_resistance(tmp_path):
    from sievepack.deck import resolved_toml
    from sievepack.runner import made_from
    from sievepack.scene import load_scene

    # a run made under another default of the rolling dashpot (0.5 at every step until 2026-12-21, then 0)
    before = load_scene(SMALL_SCENE, ["material.rolling_damping=0"])
    (tmp_path / "scene.resolved.toml").write_text(resolved_toml(before))
    assert made_from(tmp_path, load_scene(SMALL_SCENE))  # mu_r 0: the dashpot shapes nothing
    rolled = load_scene(SMALL_SCENE, ["material.rolling_friction=0.3", "material.rolling_damping=0"])
    (tmp_path / "scene.resolved.toml").write_text(resolved_toml(rolled))
    assert not made_from(tmp_path, load_scene(SMALL_SCENE, ["material.rolling_friction=0.3"]))  # with mu_r it does
    # LIGGGHTS' epsd2 has no dashpot: the LAMMPS key's default is idle there, mu_r or not
    lig = load_scene(SMALL_SCENE, ["material.rolling_friction=0.3", "engine.name=liggghts"])
    (tmp_path / "scene.resolved.toml").write_text(resolved_toml(lig).replace("rolling_damping = 0.5",
                                                                             "rolling_damping = 0.0"))
    assert "rolling_damping = 0.0" in (tmp_path / "scene.resolved.toml").read_text()
    assert made_from(tmp_path, lig)


@pytest.mark.solver
@pytest.mark.parametrize("engine", ["liggghts", "lammps"])
def test_the_measured_peak_wall_overlap_meets_the_impact_estimate(engine, tmp_path):
    # Every sphere of the first batch lands straight on the floor, the estimate's third case, so
    # the largest overlap measured in any step must come close to it and never exceed it.
    m = run_scene(SMALL_SCENE, [f"engine.name={engine}", "output.peak_overlap=true"], out=tmp_path / engine,
                  progress=False, plots=False)
    imp = m["impact"]
    assert (tmp_path / engine / "peak_overlap.txt").exists()
    assert 0.7 * imp["predicted_peak"] < imp["measured_peak_wall"] <= imp["predicted_peak"]

"""One scene, two engines: the LAMMPS deck against the LIGGGHTS one, run for real."""
import json
import os

import numpy as np
import pytest

from postproc.dumps import last_frame, read_contacts
from sievepack.deck import deck_digest, render_deck, render_scene
from sievepack.plan import deck_plan
from sievepack.errors import SievepackError
from sievepack.runner import run_scene
from sievepack.scene import REPO, load_scene

ENGINES_SCENE = REPO / "scenes" / "engines.toml"
SEEDS = (1, 2, 3)


@pytest.fixture(scope="module")
def both_engines(tmp_path_factory):
    base = tmp_path_factory.mktemp("engines")
    out = {}
    for engine in ("liggghts", "lammps"):
        out[engine] = [run_scene(ENGINES_SCENE, [f"engine.name={engine}", f"insertion.seed={s}"],
                                 out=base / f"{engine}-{s}", progress=False, plots=False) for s in SEEDS]
    return out


@pytest.mark.solver
@pytest.mark.xdist_group("engines")  # one run of both_engines for all its readers
def test_same_scene_same_specimen_in_both_engines(both_engines):
    lig, lmp = both_engines["liggghts"], both_engines["lammps"]
    assert all(m["stable"] and m["n_particles"] == 800 for m in lig + lmp)
    mean = lambda runs, k: float(np.mean([m[k] for m in runs]))  # noqa: E731
    # Seed spread measured here (4 seeds each): porosity std 0.0035 in both, coordination std 0.05.
    assert abs(mean(lig, "porosity_paper") - mean(lmp, "porosity_paper")) < 0.01
    assert abs(mean(lig, "coordination_mean") - mean(lmp, "coordination_mean")) < 0.3


@pytest.mark.solver
@pytest.mark.xdist_group("engines")  # one run of both_engines for all its readers
def test_both_engines_stop_on_the_same_ratio(both_engines):
    for engine, runs in both_engines.items():
        for m in runs:
            assert m["stability_definition"] == "mean"
            assert m["stability_ratio"] <= 0.01
            # The deck's S_c and the one recomputed from the dumps by postproc are one definition.
            assert m["stability_ratio_recomputed"] == pytest.approx(m["stability_ratio"], rel=1e-8), engine


@pytest.mark.solver
@pytest.mark.xdist_group("engines")  # one run of both_engines for all its readers
def test_lammps_pair_force_is_the_elastic_force_at_the_stop(both_engines):
    """LAMMPS sums the pair style's normal force (spring and dashpot); at the stop it is the spring's."""
    run_dir = both_engines["lammps"][0]["run_dir"]
    atoms = last_frame(f"{run_dir}/atoms.dump")
    contacts = read_contacts(f"{run_dir}/contacts.dump", atoms)
    plan = json.loads(open(f"{run_dir}/plan.json").read())
    index = {int(i): k for k, i in enumerate(atoms["id"])}
    r = atoms["radius"]
    i = np.array([index[int(x)] for x in contacts["id1"]])
    j = np.array([index[int(x)] for x in contacts["id2"]])
    elastic = 2 * plan["youngs_effective"] * r[i] * r[j] / (r[i] + r[j]) * contacts["delta"]
    total = np.linalg.norm(np.column_stack([contacts["fnx"], contacts["fny"], contacts["fnz"]]), axis=1)
    assert total.sum() == pytest.approx(elastic.sum(), rel=1e-3)


@pytest.mark.solver
def test_lammps_deck_runs_on_two_ranks(tmp_path):
    m = run_scene(REPO / "scenes" / "small.toml", ["engine.name=lammps"], out=tmp_path / "np2", np_ranks=2,
                  progress=False, plots=False)
    assert m["stable"] and m["n_particles"] == 300
    assert json.loads((tmp_path / "np2" / "manifest.json").read_text())["command"][0].endswith("mpirun")


def test_lammps_deck_holds_pre_drawn_batches(tmp_path):
    out = render_scene(REPO / "scenes" / "small.toml", ["engine.name=lammps"], tmp_path / "deck")
    deck = (out / "in.deposit").read_text()
    assert "pair_style      gran/hooke/history" in deck and "include         batches/batch_${batch}.lmp" in deck
    files = sorted((out / "batches").glob("batch_*.lmp"))
    assert len(files) == 10
    assert sum(f.read_text().count("create_atoms") for f in files) == 300


@pytest.mark.parametrize("overrides, message", [
    (["contact.model=hooke"], "use contact.model = 'hooke/stiffness'"),
    (["output.vtk=true"], "paraview.vtk is written"),
])
def test_what_the_lammps_engine_cannot_do_is_refused(overrides, message):
    with pytest.raises(SievepackError, match=message):
        deck_plan(load_scene(REPO / "scenes" / "small.toml", ["engine.name=lammps"] + overrides))


def test_batches_piling_up_in_the_region_are_refused_by_either_engine(tmp_path):
    for engine in ("liggghts", "lammps"):
        with pytest.raises(SievepackError, match="no room left for it: set insertion.interval_s"):
            render_scene(REPO / "scenes" / "small.toml", [f"engine.name={engine}", "insertion.interval_steps=50"],
                         tmp_path / engine)
        assert not (tmp_path / engine).exists()


@pytest.mark.solver
def test_rendered_lammps_deck_runs_by_hand_to_the_same_specimen(tmp_path):
    import subprocess

    from postproc.metrics import porosity_paper
    from sievepack.engines import ENGINES

    run = run_scene(REPO / "scenes" / "small.toml", ["engine.name=lammps"], out=tmp_path / "run", progress=False,
                    plots=False)
    hand = render_scene(REPO / "scenes" / "small.toml", ["engine.name=lammps"], tmp_path / "hand")
    lmp = ENGINES["lammps"].executable()
    # as docs/command-line.md says: the venv's lmp as it is, with nothing on LD_LIBRARY_PATH
    plain = {k: v for k, v in os.environ.items() if k != "LD_LIBRARY_PATH"}
    proc = subprocess.run([lmp, "-in", "in.deposit"], cwd=hand, env=plain, capture_output=True, text=True, timeout=300)
    assert proc.returncode == 0 and "SIEVEPACK END" in proc.stdout
    a, b = last_frame(tmp_path / "run" / "atoms.dump"), last_frame(hand / "atoms.dump")
    assert len(a) == len(b) == run["n_particles"] == 300
    fp = ((0, 0.2), (0, 0.2))
    assert porosity_paper(a["x"], a["y"], a["z"], a["radius"], fp)[0] == pytest.approx(
        porosity_paper(b["x"], b["y"], b["z"], b["radius"], fp)[0], abs=1e-9)


@pytest.mark.solver
def test_missing_lammps_is_explained(tmp_path, monkeypatch, capsys):
    from sievepack.cli import main
    from sievepack.engines import base

    monkeypatch.setattr(base, "VENV_BIN", tmp_path)
    monkeypatch.setenv("PATH", str(tmp_path))
    code = main(["run", str(REPO / "scenes" / "small.toml"), "--set", "engine.name=lammps",
                 "--out", str(tmp_path / "m"), "--quiet"])
    assert code == 2
    assert "LAMMPS' 'lmp' is not installed" in capsys.readouterr().err
    assert not (tmp_path / "m").exists()


@pytest.mark.solver
@pytest.mark.parametrize("engine, damping, accel", [("liggghts", "local", 0.8), ("lammps", "local", 0.8),
                                                    ("lammps", "restitution", 1.0)])
def test_local_damping_makes_the_first_batch_fall_at_0_8_g(tmp_path, engine, damping, accel):
    # YADE's local damping 0.2 scales gravity on a falling sphere by 0.8; contact dashpots leave free fall alone.
    # The first batch is still in the air at the first thermo line, so its kinetic energy measures that.
    from postproc.logparse import parse_log

    out = tmp_path / "fall"
    run_scene(REPO / "scenes" / "small.toml", [f"engine.name={engine}", f"material.damping_model={damping}",
                                               "stop.max_steps=40000"], out=out, progress=False, analyze=False)
    plan = json.loads((out / "plan.json").read_text())
    step, t, atoms, ke = next(h[:4] for h in parse_log((out / "stdout.txt").read_text()).history if h[0] > 0)
    mass = plan["density"] * 4 / 3 * np.pi * plan["sizes"]["radii"][0] ** 3
    free_fall = atoms * 0.5 * mass * (9.81 * t) ** 2
    assert atoms == plan["batch"] and ke / free_fall == pytest.approx(accel ** 2, rel=0.01)


def test_every_engine_is_one_module_with_a_template_on_the_shared_base():
    # what makes "a third engine is its module and its template" true: the scene's choices, the
    # template and the run-result names all come from the engine classes
    from sievepack.deck import RUN_RESULTS
    from sievepack.engines import ENGINES
    from sievepack.scene import SCHEMA
    from sievepack.templating import TEMPLATE_DIR

    assert SCHEMA["engine"]["name"][1] == "choice:" + "|".join(ENGINES)
    for name, engine in ENGINES.items():
        assert engine.name == name and engine.log in RUN_RESULTS and engine.executable_name
        assert engine.__module__ == f"sievepack.engines.{name}"
        text = (TEMPLATE_DIR / engine.template).read_text()
        assert text.startswith('{% extends "common/base.lmp.j2" %}')


@pytest.mark.solver
@pytest.mark.parametrize("engine", ["liggghts", "lammps"])
def test_a_sphere_thrown_up_bounces_off_the_lid_and_stays_in_play(tmp_path, engine):
    # 10 m/s upwards would carry a sphere 5 m high, far out of the 0.37 m domain: the lid brings it back
    import subprocess

    from postproc.logparse import parse_log
    from sievepack.engines import ENGINES

    deck = render_scene(REPO / "scenes" / "small.toml", [f"engine.name={engine}", "particles.count=60",
                                                         "insertion.batch_percent=50"], tmp_path / "d")
    first = deck / "batches" / "batch_1.lmp"
    first.write_text(first.read_text() + "group           thrown id 1\nvelocity        thrown set 0 0 10\n")
    eng = ENGINES[engine]
    with eng.session() as env:
        proc = subprocess.run(eng.command(1), cwd=deck, env=env, capture_output=True, text=True, timeout=300)
    summary = parse_log(proc.stdout)
    assert proc.returncode == 0 and summary.ended, proc.stdout[-2000:]
    assert summary.final_atoms == 60 and not summary.lost_atoms


def test_liggghts_runs_side_by_side_keep_their_own_openmpi_session_files():
    # OpenMPI jobs of one user share /tmp/ompi.<host>.<uid> unless told otherwise, and one ending there
    # removed a directory another was starting in; each run's directory must be its own, short enough
    # for OpenMPI's Unix sockets, and gone when the run ends
    import os
    from sievepack.engines import ENGINES

    eng = ENGINES["liggghts"]
    with eng.session() as a, eng.session() as b:
        da, db = a["OMPI_MCA_orte_tmpdir_base"], b["OMPI_MCA_orte_tmpdir_base"]
        assert da != db and os.path.isdir(da) and os.path.isdir(db) and len(da) < 40
    assert not os.path.exists(da) and not os.path.exists(db)


@pytest.mark.solver
def test_a_graded_cell_split_over_two_ranks_counts_each_contact_once(tmp_path):
    # graded LAMMPS decks compute a pair across two ranks once (newton on, ghosts by collection): the
    # contact dump must hold each pair once and the deck's S_c must be the one its dumps give
    out = tmp_path / "np2"
    m = run_scene(REPO / "scenes" / "hard-graded.toml",
                  ["engine.name=lammps", "box.sides=periodic", "box.width=0.2", "box.depth=0.2", "particles.count=600"],
                  out=out, np_ranks=2, progress=False, plots=False)
    deck = (out / "in.deposit").read_text()
    assert "newton          on off" in deck and "comm_modify     mode multi reduce/multi" in deck
    assert m["stable"] and m["n_particles"] == 600
    atoms = last_frame(out / "atoms.dump")
    contacts = read_contacts(out / "contacts.dump", atoms)
    pairs = {tuple(sorted((int(a), int(b)))) for a, b in zip(contacts["id1"], contacts["id2"])}
    assert len(pairs) == len(contacts) > 100
    assert m["stability_ratio_recomputed"] == pytest.approx(m["stability_ratio_at_stop"], rel=0.25)


def test_the_parallel_layout_is_left_out_of_the_deck_digest():
    # newton and comm settings reorder sums as the rank count does: records made under others stay valid
    deck = render_deck(deck_plan(load_scene(REPO / "scenes" / "table2-demo.toml")))
    assert "newton          on off" in deck
    old = deck.replace("newton          on off", "newton          off").replace("mode multi reduce/multi", "mode multi")
    assert deck_digest(old) == deck_digest(deck)
    assert deck_digest(deck.replace("damping/cundall 0.2", "damping/cundall 0.3")) != deck_digest(deck)
    # and every deck keeps the digest it had before: the records of all studies are checked against it
    import hashlib
    mono = (REPO / "tests" / "golden" / "base.deposit").read_text()
    kept, inside = [], False
    for ln in mono.splitlines():  # the digest as it was: commands, checkpoint blocks left out
        mark = ln.strip()
        inside = (inside or mark.startswith("# <checkpoint>")) and not mark.startswith("# </checkpoint>")
        if mark and not mark.startswith("#") and not inside:
            kept.append(ln.rstrip())
    assert deck_digest(mono) == hashlib.sha256("\n".join(kept).encode()).hexdigest()
    assert deck_digest(deck) == deck_digest(old) != deck_digest(mono)

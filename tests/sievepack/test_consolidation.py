"""[consolidation]: the plan's checks, the deck stages only where a scene asks, and real LAMMPS runs that bring a
bed to its levels (oedometric in the deposit deck, isotropic from a finished run's specimen)."""
import json
import math
from pathlib import Path

import pytest

from sievepack.cli import main
from sievepack.consolidation import inertial_number, mean_overlap_over_radius, strain_rate_for
from sievepack.deck import render_scene
from sievepack.errors import SievepackError
from sievepack.plan import deck_plan
from sievepack.scene import load_scene

from conftest import SMALL_SCENE as SMALL_SCENE_WALLED, two_size_cell

# 400 spheres of two sizes in a periodic cell, released on the bed: deposits in a few seconds
SCENE = two_size_cell("cons", 400, "batch_percent = 25\n")
OEDOMETER = """
[consolidation]
mode = "oedometric"
stresses = [20e3, 50e3, 20e3]
max_steps = 100000
"""


@pytest.fixture
def scene_file(tmp_path):
    def write(extra: str = "", name: str = "cons.toml") -> Path:
        p = tmp_path / name
        p.write_text(SCENE + extra)
        return p
    return write


def test_the_overlap_estimate_follows_love_weber_and_the_rate_the_inertial_number():
    # 4 pi sigma / ((1 - n) Z E): the paper's 15 MPa reaches 1 % near 35 kPa and 5 % near 175 kPa
    assert mean_overlap_over_radius(35e3, 15e6) == pytest.approx(0.01, rel=0.05)
    assert mean_overlap_over_radius(175e3, 15e6) == pytest.approx(0.05, rel=0.05)
    rate = strain_rate_for(1e-3, 0.02, 2600.0, 1e5)
    assert inertial_number(rate, 0.02, 2600.0, 1e5) == pytest.approx(1e-3)


def test_a_scene_without_consolidation_renders_no_lid_and_one_with_it_renders_each_level(scene_file, tmp_path):
    plain = render_scene(scene_file(), out=tmp_path / "plain").joinpath("in.deposit").read_text()
    assert "region          lid" not in plain and "controller" not in plain and "levels/" not in plain
    deck = render_scene(scene_file(OEDOMETER), out=tmp_path / "cons").joinpath("in.deposit").read_text()
    assert "region          lid plane" in deck and "fix             lid_servo all controller" in deck
    for k in (1, 2, 3):
        assert f"# --- level {k}:" in deck and f"levels/0{k}/atoms.dump" in deck
    assert "(unloading)" in deck.split("# --- level 3:")[1].splitlines()[0]
    assert "deform" not in deck  # oedometric: the sides are held
    # the damping is defined again after the lid, so that it scales the lid's force too
    assert deck.index("fix             w_lid1") < deck.rindex("fix             local_damping")


@pytest.mark.parametrize("extra, message", [
    ('[consolidation]\nstresses = [1e5]\n', "consolidation.mode = 'off'"),
    ('[consolidation]\nmode = "oedometric"\n', "needs the levels"),
    ('[consolidation]\nmode = "oedometric"\nstresses = [0.0]\n', "within 1..1e9 Pa"),
    ('[consolidation]\nmode = "oedometric"\nstresses = [1e5]\nstrain_rate = 1.0\ninertial_number = 1e-4\n', "both given"),
    ('[consolidation]\nmode = "isotropic"\nstresses = [1e5]\n', None),
    ('[engine]\nname = "liggghts"\n[consolidation]\nmode = "oedometric"\nstresses = [1e5]\n', "engine.name = 'lammps'"),
])
def test_bad_consolidation_keys_are_refused_naming_the_key(scene_file, extra, message):
    if message is None:  # isotropic on walls: the walled box's plan refuses it, naming box.sides
        scene = load_scene(scene_file(extra), ["box.sides=walls"])
        with pytest.raises(SievepackError, match="box.sides = 'periodic'"):
            deck_plan(scene)
        return
    with pytest.raises(SievepackError, match=message):
        load_scene(scene_file(extra))


def test_a_stress_that_presses_the_contacts_too_deep_is_refused_naming_the_fix(scene_file, capsys):
    path = scene_file('[consolidation]\nmode = "oedometric"\nstresses = [2e6]\n')
    assert main(["render", str(path), "-o", str(path.parent / "deck")]) == 2
    err = capsys.readouterr().err.strip().splitlines()
    assert len(err) == 1 and "material.youngs_modulus" in err[0] and "material.stiffness_scale" in err[0]
    plan = deck_plan(load_scene(scene_file('[consolidation]\nmode = "oedometric"\nstresses = [3e5]\n')))
    assert any("overlaps" in w for w in plan["consolidation"]["warnings"])  # 1-5 %: warned, not refused
    fast = deck_plan(load_scene(scene_file('[consolidation]\nmode = "oedometric"\nstresses = [1e5]\nstrain_rate = 50.0\n')))
    assert any("not quasi-static" in w for w in fast["consolidation"]["warnings"])


@pytest.mark.solver
def test_an_oedometric_run_reaches_each_level_and_both_stress_measures_agree(scene_file, tmp_path):
    from sievepack.runner import run_scene
    m = run_scene(scene_file(OEDOMETER), out=tmp_path / "run", progress=False, plots=False)
    c = m["consolidation"]
    assert c["mode"] == "oedometric" and c["gravity"] is True and len(c["levels"]) == 3
    for lv in c["levels"]:
        assert lv["stable"], lv
        assert abs(lv["stress_boundary"]["zz"] - lv["target_stress"]) <= 0.01 * lv["target_stress"] + 1e-9
        # the core's sigma_zz is the lid's plus the weight above the core's middle, within a few percent
        assert abs(lv["stress_agreement_zz"]) < 0.05, lv
        assert lv["inertial_number"] <= 1.05e-3  # the rate cap holds the boundaries quasi-static
        for f in ("atoms.dump", "contacts.dump", "specimen.data", "specimen.restart"):
            assert (tmp_path / "run" / "levels" / f"{lv['level']:02d}" / f).exists()
    dep, l1, l2, l3 = c["deposited"], *c["levels"]
    # loading compresses the bed; the unloading step swells it a little, far less than it compressed
    assert dep["void_ratio"] > l1["void_ratio"] > l2["void_ratio"]
    assert l2["void_ratio"] <= l3["void_ratio"] < l1["void_ratio"]
    # K0 of a loaded bed of 18 deg spheres lies near Jaky's 1 - sin(phi); an unloaded (overconsolidated) one is higher
    assert 0.5 < l2["k0"] < 0.9
    assert l3["k0"] > l2["k0"]
    assert l1["compression_index"] > 0 and l3["compression_index_note"].startswith("swelling")
    # the run's own specimen is the last level's
    assert m["porosity_bulk"] == pytest.approx(l3["porosity_bulk"], abs=1e-5)  # a few steps on
    report = (tmp_path / "run" / "report.md").read_text()
    assert "## Consolidation (oedometric, gravity on)" in report and "3 (unloading)" in report


@pytest.mark.solver
def test_consolidate_takes_a_finished_specimen_to_an_isotropic_stress_in_a_new_directory(scene_file, tmp_path, capsys):
    from sievepack.runner import run_scene
    src = tmp_path / "deposited"
    run_scene(scene_file(), out=src, progress=False, plots=False)
    before = {p.name: p.stat().st_mtime_ns for p in src.iterdir()}
    out = tmp_path / "iso"
    assert main(["consolidate", str(src), "--out", str(out), "--quiet", "--no-plots",
                 "--set", "consolidation.mode=isotropic", "--set", "consolidation.stresses=[30e3]"]) == 0
    assert "level 1: target 30 kPa" in capsys.readouterr().out
    assert {p.name: p.stat().st_mtime_ns for p in src.iterdir()} == before  # the old run is only read
    m = json.loads((out / "metrics.json").read_text())
    lv = m["consolidation"]["levels"][0]
    assert lv["stable"] and m["consolidation"]["gravity"] is False
    for k in ("xx", "yy", "zz"):
        assert lv["stress_boundary"][k] == pytest.approx(30e3, rel=0.011)
    assert 0.85 < lv["k0"] < 1.15  # isotropic: the core's stress is the same every way, within its sampling
    assert lv["stress_agreement_zz"] == pytest.approx(0.0, abs=0.05)
    assert json.loads((out / "manifest.json").read_text())["consolidated_from"] == str(src.resolve())
    # into itself, from something that is not a finished run, or without levels: one line, exit 2
    levels = ["--set", "consolidation.mode=isotropic", "--set", "consolidation.stresses=[3e4]"]
    for args in (["consolidate", str(src), "--out", str(src)] + levels,
                 ["consolidate", str(tmp_path), "--out", str(tmp_path / "x")] + levels,
                 ["consolidate", str(src), "--out", str(tmp_path / "y")]):
        assert main(args) == 2
        err = capsys.readouterr().err.strip().splitlines()
        assert len(err) == 1 and err[0].startswith("sievepack: error:")


@pytest.mark.solver
def test_a_walled_oedometer_reads_the_lid_pressing_its_middle_harder_than_its_wall_layers(tmp_path):
    from sievepack.runner import run_scene
    m = run_scene(SMALL_SCENE_WALLED, ["particles.count=1200", "insertion.interval_steps=8000", "material.youngs_modulus=1e8",
                                      "consolidation.mode=oedometric", "consolidation.stresses=[20e3]"],
                  out=tmp_path / "walled", progress=False, plots=False)
    (lv,) = m["consolidation"]["levels"]
    assert lv["stable"] and abs(lv["stress_boundary"]["zz"] - 20e3) <= 200
    # frictionless walls, yet not one stress across the box: the denser middle carries more than the mean
    assert lv["stress_lid_over_core_zz"] > 1.2 * lv["stress_boundary"]["zz"]
    assert lv["stress_boundary"]["zz"] < lv["stress_core"]["zz"] < lv["stress_lid_over_core_zz"] + lv["weight_above_core_middle"]
    assert 0.5 < lv["k0"] < 0.9  # the side walls hold the bed: sigma_xx from their force, K0 near Jaky's

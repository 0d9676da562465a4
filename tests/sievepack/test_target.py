"""A specimen at the density asked for: the deposition friction as the control, calibrated, judged."""
import json

import pytest

from conftest import SMALL_SCENE
from postproc.metrics import porosity_as, target_verdict
from sievepack.cli import main
from sievepack.errors import SievepackError
from sievepack.scene import load_scene
from sievepack.target import choose, target_porosity

# a periodic cell of the small scene's spheres deep enough for a core box: 600 spheres, about 7 d deep
CELL = ["box.sides=periodic", "box.width=0.16", "box.depth=0.16", "particles.count=600"]


def test_a_target_in_any_quantity_is_a_porosity():
    assert target_porosity(load_scene(None, ["target.void_ratio=0.6"]))[2] == pytest.approx(0.375)
    q = target_porosity(load_scene(None, ["target.relative_density=50", "material.e_min=0.5", "material.e_max=0.9"]))
    assert q[:2] == ("relative_density", 50) and q[2] == pytest.approx(0.7 / 1.7)
    assert porosity_as("relative_density", 0.7 / 1.7, 0.5, 0.9) == pytest.approx(50)
    assert target_porosity(load_scene(None)) is None


@pytest.mark.parametrize("sets, message", [
    (["target.porosity=0.4", "target.void_ratio=0.6"], "both given; a specimen has one target"),
    (["target.relative_density=70"], "needs material.e_min and material.e_max (the laboratory's limits of this "
                                     "soil), or `sievepack limits` run for it first"),
    (["target.porosity=1.2"], "target.porosity"),
    (["target.porosity=0.4"], "too thin for a core box; raise particles.count"),  # the small bed, 300 spheres
])
def test_a_target_that_cannot_be_is_one_line(sets, message, capsys, tmp_path, monkeypatch):
    from sievepack import cells

    monkeypatch.setattr(cells, "REPO", tmp_path)  # no `sievepack limits` of this soil here
    args = ["run", str(SMALL_SCENE), "--out", str(tmp_path / "r"), "--quiet"]
    for s in sets:
        args += ["--set", s]
    assert main(args) == 2
    err = capsys.readouterr().err
    assert message in err and len(err.strip().splitlines()) == 1 and not (tmp_path / "r").exists()


def test_the_friction_is_interpolated_and_a_target_outside_the_calibration_refused():
    points = [{"deposition_friction_deg": d, "porosity": p, "uncertainty": 0.005, "stable": True, "failed": None,
               "run_dir": "runs/calibration/x/dep" + str(d)} for d, p in ((0, 0.36), (20, 0.40), (45, 0.41))]
    mu, reach = choose(points, 0.38, "s.toml")
    assert mu == pytest.approx(10) and reach == (0.36, 0.41)
    with pytest.raises(SievepackError, match=r"s.toml: target porosity 0.3000 is outside .* 0.3600-0.4100"):
        choose(points, 0.30, "s.toml")


def test_a_target_is_met_within_the_interval_and_tolerance():
    ask = {"quantity": "void_ratio", "value": 0.6, "porosity": 0.375, "tolerance": 0.005}
    assert target_verdict(ask, 0.381, 0.002)["met"]
    missed = target_verdict(ask, 0.385, 0.002)
    assert not missed["met"] and "target missed" in missed["problem"] and missed["achieved"] == pytest.approx(0.385 / 0.615)


@pytest.mark.solver
@pytest.mark.parametrize("engine", ["lammps", "liggghts"])
def test_the_deposition_friction_acts_and_is_restored(engine, tmp_path):
    # deposited at 60 deg, restored to 1 deg: the arches of the rough deposition slip and the bed closes up,
    # so it ends with more contacts than the same bed kept at 60 deg (measured 4.7 against 4.0 on both engines)
    from sievepack.runner import run_scene

    sets = [f"engine.name={engine}", "material.friction_deg=1"]
    restored = run_scene(SMALL_SCENE, sets + ["material.deposition_friction_deg=60"], out=tmp_path / "r", progress=False)
    kept = run_scene(SMALL_SCENE, [f"engine.name={engine}", "material.friction_deg=60"], out=tmp_path / "k",
                     progress=False)
    assert restored["stable"] and kept["stable"]
    assert restored["coordination_mean"] > kept["coordination_mean"] + 0.3
    assert "SIEVEPACK DEPOSITED" in (tmp_path / "r" / "stdout.txt").read_text()


@pytest.mark.solver
@pytest.mark.parametrize("engine", ["lammps", "liggghts"])
def test_a_targeted_run_meets_its_void_ratio_and_an_unreachable_one_is_refused_at_once(engine, tmp_path, capsys,
                                                                                       monkeypatch):
    from sievepack import target as T

    monkeypatch.setattr(T, "REPO", tmp_path)  # the calibration kept beside this test's runs
    args = ["run", str(SMALL_SCENE), "--quiet"] + [a for s in CELL + [f"engine.name={engine}"] for a in ("--set", s)]
    assert main(args + ["--set", "target.void_ratio=0.64", "--out", str(tmp_path / "t")]) == 0
    t = json.loads((tmp_path / "t" / "metrics.json").read_text())["target"]
    assert t["met"] and abs(t["achieved_porosity"] - 0.64 / 1.64) <= t["uncertainty"] + t["tolerance"]
    assert len(t["calibration"]) == 3 and 0 < t["deposition_friction_deg"] < 45
    assert "## Target density" in (tmp_path / "t" / "report.md").read_text()
    capsys.readouterr()
    # the same cell again: its calibration is reused, so the refusal runs no solver at all
    kept = {p: p.stat().st_mtime_ns for p in (tmp_path / "runs" / "calibration").rglob("metrics.json")}
    assert main(args + ["--set", "target.porosity=0.2", "--out", str(tmp_path / "u")]) == 2
    assert {p: p.stat().st_mtime_ns for p in (tmp_path / "runs" / "calibration").rglob("metrics.json")} == kept
    err = capsys.readouterr().err
    assert "target porosity 0.2000 is outside" in err and len(err.strip().splitlines()) == 1
    assert not (tmp_path / "u").exists()

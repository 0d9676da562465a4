"""A specimen at the density asked for: the deposition friction as the control, calibrated, judged."""
import json

import pytest

from conftest import SMALL_SCENE
from postproc.metrics import porosity_as, target_verdict
from sievepack.cli import main
from sievepack.errors import SievepackError
from sievepack.scene import load_scene
from sievepack.target import cell_porosity, choose, controls, corrected_aim, interpolate, secant, target_porosity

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
    (["target.porosity=0.4", "material.deposition_friction_deg=20"],
     "the scene fixes both: material.deposition_friction_deg and the arrival (insertion.drop_height); leave one free"),
])
def test_a_target_that_cannot_be_is_one_line(sets, message, capsys, tmp_path, monkeypatch):
    monkeypatch.setenv("SIEVEPACK_WORK", str(tmp_path))  # no `sievepack limits` of this soil here
    args = ["run", str(SMALL_SCENE), "--out", str(tmp_path / "r"), "--quiet"]
    for s in sets:
        args += ["--set", s]
    assert main(args) == 2
    err = capsys.readouterr().err
    assert message in err and len(err.strip().splitlines()) == 1 and not (tmp_path / "r").exists()


def test_the_friction_is_interpolated_and_a_target_outside_the_calibration_refused():
    points = [{"deposition_friction_deg": d, "porosity": p, "uncertainty": 0.005, "stable": True, "failed": None,
               "arrival": "fixed release from 4 m", "run_dir": "runs/calibration/x/dep" + str(d)}
              for d, p in ((0, 0.36), (20, 0.40), (45, 0.41))]
    mu, reach = choose(points, 0.38, "s.toml")
    assert mu == pytest.approx(10) and reach == (0.36, 0.41)
    with pytest.raises(SievepackError, match=r"s.toml: target porosity 0.3000 is outside .* 0.3600-0.4100"):
        choose(points, 0.30, "s.toml")


def test_a_control_the_scene_gives_stays_fixed():
    assert controls(load_scene(None)) == (True, True)  # the built-in base case leaves both at their defaults
    assert controls(load_scene(SMALL_SCENE)) == (True, False)  # it gives insertion.drop_height
    assert controls(load_scene(SMALL_SCENE, ["target.arrival=free"])) == (True, True)
    assert controls(load_scene(None, ["insertion.release=above_bed"])) == (True, False)
    assert controls(load_scene(None, ["target.arrival=scene"])) == (True, False)
    assert controls(load_scene(None, ["material.deposition_friction_deg=10"])) == (False, True)


@pytest.mark.parametrize("fixed", [["insertion.release=above_bed", "insertion.gap=0"],  # the scene's arrival
                                   ["material.deposition_friction_deg=30"]])  # the scene's friction
def test_beyond_the_controls_the_scene_leaves_free_rolling_resistance_is_the_third(fixed, monkeypatch):
    """A scene that fixes its arrival (the demo) or its friction still gets rolling resistance for a target
    looser than the rest reach. The cells are replaced by a law: looser with friction and with mu_r."""
    import sievepack.target as T

    asked = []

    def cells(scene_path, cell, runs, source, progress=False, tolerance=None):
        out = []
        for sets, deg in runs:
            mu_r = next((float(x.split("=")[1]) for x in sets if x.startswith("material.rolling_friction=")), 0.0)
            asked.append((deg, mu_r))
            out.append({"deposition_friction_deg": deg, "arrival": "on the bed", "arrival_set": sets, "gap": 0.0,
                        "rolling_friction": mu_r, "porosity": 0.30 + 0.0005 * deg + 0.05 * mu_r, "uncertainty": 0.01,
                        "wall_s": 1.0, "stable": True, "failed": None, "run_dir": "x"})
        return out

    monkeypatch.setattr(T, "_points", cells)
    monkeypatch.setattr(T.arrival, "gap_levels", lambda scene_path, cell: [0.0, 0.01, 0.04])
    scene = load_scene(None, fixed)
    chosen = T.calibrate(None, fixed, scene, 0.34)
    assert chosen["control"] == "rolling_friction"
    # the law is linear in mu_r, so the interpolated mu_r gives the target exactly at the loosest friction tried
    assert chosen["deposition_friction_deg"] == max(deg for deg, _ in asked)
    assert 0.30 + 0.0005 * chosen["deposition_friction_deg"] + 0.05 * chosen["value"] == pytest.approx(0.34)
    assert any(mu_r > 0 for _, mu_r in asked)
    # with the scene's own mu_r the third control stays fixed, and the target is refused
    with pytest.raises(SievepackError, match="outside what"):
        T.calibrate(None, fixed + ["material.rolling_friction=0.1"],
                    load_scene(None, fixed + ["material.rolling_friction=0.1"]), 0.34)


def test_the_arrival_is_interpolated_in_the_gap_which_densifies():
    points = [{"gap": g, "porosity": p} for g, p in ((0.0, 0.41), (1.0, 0.39), (4.0, 0.38))]
    assert interpolate(points, 0.40, "gap") == pytest.approx(0.5)
    assert interpolate(points, 0.42, "gap") is None


def test_a_miss_corrects_the_aim_by_the_offset_between_the_scene_and_its_cell():
    # measured on the base case: the cell reads 0.3585 at mu_dep 20 deg, the full scene about 0.008 looser
    line = [{"deposition_friction_deg": d, "porosity": p} for d, p in ((0, 0.343), (20, 0.3585), (45, 0.369))]
    mu = interpolate(line, 0.36, "deposition_friction_deg")
    predicted = cell_porosity(line, "deposition_friction_deg", mu)
    assert predicted == pytest.approx(0.36)
    aim, mu2 = corrected_aim(line, "deposition_friction_deg", 0.36, 0.368, predicted)
    assert aim == pytest.approx(0.352) and mu2 < mu and cell_porosity(line, "deposition_friction_deg", mu2) == pytest.approx(0.352)
    assert corrected_aim(line, "deposition_friction_deg", 0.345, 0.36, 0.345)[1] is None  # beyond the line


def test_after_two_full_runs_the_scene_s_own_slope_sets_the_next():
    # measured on Table 2 x20, e = 0.40 asked (n 0.2857): 13.3 deg gave 0.302, 7.77 deg gave 0.278
    line = [{"deposition_friction_deg": d, "porosity": p} for d, p in ((0, 0.246), (20, 0.3055), (45, 0.324))]
    mu = secant(13.3, 0.302, 7.77, 0.278, 0.2857, line, "deposition_friction_deg")
    assert mu == pytest.approx(7.77 + 0.0077 / 0.024 * 5.53, abs=1e-6)
    assert secant(13.3, 0.302, 7.77, 0.278, 0.45, line, "deposition_friction_deg") == 45  # kept in the calibrated range
    assert secant(1.0, 0.3, 2.0, 0.3, 0.31, line, "deposition_friction_deg") is None


def test_a_target_is_met_within_the_interval_and_tolerance():
    ask = {"quantity": "void_ratio", "value": 0.6, "porosity": 0.375, "tolerance": 0.005}
    assert target_verdict(ask, 0.381, 0.002)["met"] and not target_verdict(ask, 0.381, 0.002)["on_target"]
    assert target_verdict(ask, 0.378, 0.002)["on_target"]
    missed = target_verdict(ask, 0.385, 0.002)
    assert not missed["met"] and "target missed" in missed["problem"] and missed["achieved"] == pytest.approx(0.385 / 0.615)
    # the reach it reports for the scene is the cells' moved by this run's offset from its cell
    reach = target_verdict({**ask, "cell_porosity": 0.380, "reachable_porosity": [0.36, 0.42]}, 0.372, 0.004)
    assert reach["reachable_porosity_scene"] == pytest.approx([0.352, 0.412])
    assert target_verdict(ask, 0.372, 0.004)["reachable_porosity_scene"] is None


@pytest.mark.solver
@pytest.mark.parametrize("engine", ["lammps", "liggghts"])
def test_the_deposition_friction_acts_and_is_restored(engine, tmp_path):
    # deposited at 60 deg, restored to 1 deg: the arches of the rough deposition slip and the bed closes up,
    # so it ends with more contacts than the same bed kept at 60 deg (measured 4.7 against 4.0 on both engines)
    from sievepack.runner import run_scene

    sets = [f"engine.name={engine}", "material.friction_deg=1"]
    restored = run_scene(SMALL_SCENE, sets + ["material.deposition_friction_deg=60"], out=tmp_path / "r", progress=False,
                         plots=False)
    kept = run_scene(SMALL_SCENE, [f"engine.name={engine}", "material.friction_deg=60"], out=tmp_path / "k",
                     progress=False, plots=False)
    assert restored["stable"] and kept["stable"]
    assert restored["coordination_mean"] > kept["coordination_mean"] + 0.3
    assert "SIEVEPACK DEPOSITED" in (tmp_path / "r" / "stdout.txt").read_text()


@pytest.fixture(scope="module")
def calibration_home(tmp_path_factory):
    """One runs/calibration/ for this module's targeted runs, so that they share the cells they have in common
    (the reuse is part of what they test)."""
    return tmp_path_factory.mktemp("home")


# the 600-sphere cell claims about +-0.01: under a tighter tolerance every calibration cell is replicated (tested
# on its own below), which would triple these tests' solver time
LOOSE = ["target.tolerance=0.015"]


def _targeted(engine, sets, out):
    args = ["run", str(SMALL_SCENE), "--quiet", "--no-plots", "--out", str(out)]
    return main(args + [a for s in CELL + LOOSE + [f"engine.name={engine}"] + sets for a in ("--set", s)])


@pytest.mark.solver
@pytest.mark.parametrize("engine", ["lammps", "liggghts"])
@pytest.mark.xdist_group("calibration")  # the cells calibration_home holds are shared
def test_a_targeted_run_meets_its_void_ratio_and_an_unreachable_one_is_refused_at_once(engine, tmp_path, capsys,
                                                                                       monkeypatch, calibration_home):
    from sievepack import target as T

    monkeypatch.setenv("SIEVEPACK_WORK", str(calibration_home))
    assert _targeted(engine, ["target.void_ratio=0.64"], tmp_path / "t") == 0
    t = json.loads((tmp_path / "t" / "metrics.json").read_text())["target"]
    assert t["met"] and abs(t["achieved_porosity"] - 0.64 / 1.64) <= t["uncertainty"] + t["tolerance"]
    assert len(t["calibration"]) == 3 and 0 < t["deposition_friction_deg"] < 45
    assert t["controls"] == ["deposition friction"] and t["arrival"] == "fixed release from 0.3 m"
    assert "## Target density" in (tmp_path / "t" / "report.md").read_text()
    capsys.readouterr()
    # the same cell again: its calibration is reused, so the refusal runs no solver at all
    kept = {p: p.stat().st_mtime_ns for p in (calibration_home / "runs" / "calibration").rglob("metrics.json")}
    assert _targeted(engine, ["target.porosity=0.2"], tmp_path / "u") == 2
    assert {p: p.stat().st_mtime_ns for p in (calibration_home / "runs" / "calibration").rglob("metrics.json")} == kept
    err = capsys.readouterr().err
    assert "target porosity 0.2000 is outside" in err and "target.arrival = free" in err
    assert len(err.strip().splitlines()) == 1 and not (tmp_path / "u").exists()


@pytest.mark.solver
@pytest.mark.xdist_group("calibration")  # the cells calibration_home holds are shared
def test_a_target_looser_than_friction_gives_moves_to_a_gentler_arrival(tmp_path, monkeypatch, calibration_home):
    # from the scene's 0.3 m drop, mu_dep 45 deg reaches 0.421; released on the bed, 0.426 (measured)
    from sievepack import target as T

    monkeypatch.setenv("SIEVEPACK_WORK", str(calibration_home))
    # tolerance 0.01: the 600-sphere cell's own runs scatter by about 0.006 (a full run at 40 deg read 0.4345
    # where the 45 deg cell read 0.426), more than the default 0.005 of the window 0.421-0.426 allows
    assert _targeted("lammps", ["target.arrival=free", "target.porosity=0.424", "target.tolerance=0.01"],
                     tmp_path / "t") == 0
    t = json.loads((tmp_path / "t" / "metrics.json").read_text())["target"]
    assert t["met"] and t["controls"] == ["deposition friction", "arrival"]
    assert t["arrival"] == "released on the bed's top, gap 0 m" and len(t["calibration"]) >= 5
    scene_line, gentle = t["calibration"][:3], t["calibration"][3:]
    assert max(p["porosity"] for p in scene_line) < 0.424 <= max(p["porosity"] for p in gentle)
    # the gentle line starts from its most friction (the looser side) and stops once it brackets the target
    assert [p["deposition_friction_deg"] for p in gentle][-2:] == [20, 45]
    assert load_scene(tmp_path / "t" / "scene.resolved.toml")["insertion"]["release"] == "above_bed"


@pytest.mark.solver
@pytest.mark.xdist_group("calibration")  # the cells calibration_home holds are shared
def test_with_the_friction_fixed_the_arrival_alone_reaches_the_target(tmp_path, monkeypatch, calibration_home):
    from sievepack import target as T

    monkeypatch.setenv("SIEVEPACK_WORK", str(calibration_home))
    sets = ["target.arrival=free", "material.deposition_friction_deg=20", "target.porosity=0.40"]
    assert _targeted("lammps", sets, tmp_path / "t") == 0
    t = json.loads((tmp_path / "t" / "metrics.json").read_text())["target"]
    assert t["met"] and t["controls"] == ["arrival"] and t["deposition_friction_deg"] == 20
    gaps = [p["gap"] for p in t["calibration"]]
    assert gaps[0] == 0 and gaps == sorted(gaps) and 0 < float(t["arrival_set"][1].split("=")[1]) < gaps[-1]


@pytest.mark.solver
def test_two_targeted_runs_of_one_soil_started_together_share_their_calibration(tmp_path):
    # two processes, one fresh cache: the second waits for each cell the first is making and reuses it
    import os
    import subprocess
    import sys

    env = {**os.environ, "SIEVEPACK_WORK": str(tmp_path / "home")}
    sets = [a for s in CELL + LOOSE + ["engine.name=lammps"] for a in ("--set", s)]
    procs = [subprocess.Popen([sys.executable, "-m", "sievepack.cli", "run", str(SMALL_SCENE), "--quiet", "--no-plots",
                               "--out", str(tmp_path / name), "--set", f"target.void_ratio={e}"] + sets,
                              env=env, stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True)
             for name, e in (("a", 0.64), ("b", 0.65))]
    results = [p.communicate(timeout=600) for p in procs]
    for p, (out, err) in zip(procs, results):
        assert p.returncode == 0, err
        assert "a run directory exists already" not in err and "Traceback" not in err
    cells = sorted((tmp_path / "home" / "runs" / "calibration").glob("*/dep*"))
    assert cells and all((c / "metrics.json").exists() for c in cells)
    # one calibration, made once: no cell was kept aside as a replaced copy
    assert not list((tmp_path / "home" / "runs" / "calibration").glob("*/*.replaced-*"))
    ta = json.loads((tmp_path / "a" / "metrics.json").read_text())["target"]
    tb = json.loads((tmp_path / "b" / "metrics.json").read_text())["target"]
    assert [c["porosity"] for c in ta["calibration"]] == [c["porosity"] for c in tb["calibration"]]


def test_a_rolling_line_is_extended_only_when_the_aim_lies_past_its_loosest_point():
    from sievepack.target import ROLLING_EXTENSIONS, next_extension
    line = [{"rolling_friction": 0.0, "porosity": 0.40}, {"rolling_friction": 0.1, "porosity": 0.424},
            {"rolling_friction": 0.3, "porosity": 0.423}, {"rolling_friction": 1.0, "porosity": 0.447}]
    assert next_extension(line, 0.452) == 3.0  # the issue's case: the corrected aim past mu_r 1's 0.447
    assert next_extension(line, 0.44) is None  # inside the line: read off it
    # mu_r 3 not loose enough: 10, the scene's upper bound, is tried before a miss; after it, nothing
    assert next_extension(line + [{"rolling_friction": 3.0, "porosity": 0.46}], 0.47) == 10.0
    assert next_extension(line + [{"rolling_friction": r, "porosity": 0.46} for r in ROLLING_EXTENSIONS], 0.47) is None


def test_a_miss_that_no_further_attempt_can_reach_says_why_and_what_would(tmp_path):
    from sievepack.target import _say_why, why_missed
    line = [{"rolling_friction": r, "porosity": n} for r, n in ((0.0, 0.40), (1.0, 0.447), (3.0, 0.46), (10.0, 0.47))]
    why = why_missed({"control": "rolling_friction", "line": line}, 0.48, load_scene(None))
    assert "0.4800 on the cell" in why and "0.4000-0.4700" in why and "even rolling resistance mu_r 10" in why
    dense = why_missed({"control": "deposition_friction_deg", "line": line}, 0.39, load_scene(None))
    assert "a denser specimen needs a harder arrival" in dense
    problem = "target missed: porosity 0.4500, not within 0.0050 (its 95 % half-width) + 0.005 of the target 0.4700"
    (tmp_path / "metrics.json").write_text(json.dumps({"target": {"problem": problem}}))
    (tmp_path / "report.md").write_text(f"- {problem}\n")
    _say_why({"run_dir": str(tmp_path), "target": {"problem": problem}}, why)
    assert json.loads((tmp_path / "metrics.json").read_text())["target"]["problem"] == f"{problem}; no further attempt: {why}"
    assert (tmp_path / "report.md").read_text() == f"- {problem}; no further attempt: {why}\n"


def test_a_targeted_run_answers_in_the_quantity_it_was_asked_for():
    from sievepack.cli import target_line
    t = {"quantity": "relative_density", "value": 50.0, "porosity": 0.40, "achieved": 52.8, "achieved_porosity": 0.398,
         "uncertainty": 0.004, "met": True, "deposition_friction_deg": 12.0, "arrival": "above the bed", "attempt": 1}
    line = target_line(t)
    assert line.startswith("target: relative_density 50 % asked (porosity 0.400); achieved relative_density 52.8 %, "
                           "porosity 0.398 +- 0.004, met")
    e = target_line({**t, "quantity": "void_ratio", "value": 0.6, "achieved": 0.6124})
    assert "void_ratio 0.6 asked" in e and "achieved void_ratio 0.6124, porosity" in e
    assert "achieved porosity 0.398" in target_line({**t, "quantity": "porosity", "value": 0.4})
    assert "; deposition friction 12.0 deg, arrival" in line
    assert "deposition friction 45.0 deg, rolling resistance mu_r 2.12, arrival" in \
        target_line({**t, "deposition_friction_deg": 45, "rolling_friction": 2.116})
    missed = target_line({**t, "met": False, "reachable_porosity_scene": [0.352, 0.412]})
    assert missed.endswith("; this scene reaches porosity 0.352-0.412 (the cells' reach moved by its offset)")


def test_replicate_cells_narrow_a_point_as_one_over_the_root_of_their_number():
    from sievepack.target import replicate_mean
    ms = [{"porosity_bulk": 0.424, "porosity_bulk_uncertainty": 0.012},
          {"porosity_bulk": 0.430, "porosity_bulk_uncertainty": 0.010},
          {"porosity_bulk": 0.418, "porosity_bulk_uncertainty": 0.014}]
    por, half = replicate_mean(ms)
    assert por == pytest.approx(0.424) and half == pytest.approx(0.012 / 3 ** 0.5)
    assert replicate_mean(ms[:1]) == (0.424, 0.012)
    assert replicate_mean(ms + [{"porosity_bulk": None}]) == (None, None)
    assert replicate_mean([{"porosity_bulk": 0.42, "porosity_bulk_uncertainty": None}]) == (0.42, None)


@pytest.mark.solver
def test_a_calibration_cell_wider_than_the_tolerance_is_replicated(tmp_path, monkeypatch):
    # a tolerance no single cell meets: each point takes REPLICATES_MAX cells on successive seeds, and is their mean
    import sievepack.target as T
    monkeypatch.setenv("SIEVEPACK_WORK", str(tmp_path))
    cell = CELL + T.cell_overrides(load_scene(SMALL_SCENE, CELL))
    points = T._points(SMALL_SCENE, cell, [([], 0.0)], "test", tolerance=1e-6)
    p = points[0]
    assert p["cells"] == T.REPLICATES_MAX and len(set(p["cell_porosities"])) == T.REPLICATES_MAX
    assert p["porosity"] == pytest.approx(sum(p["cell_porosities"]) / T.REPLICATES_MAX)
    # without a tolerance (limits), one cell, the first of the three: reused, not run again
    again = T._points(SMALL_SCENE, cell, [([], 0.0)], "test")
    assert again[0]["cells"] == 1 and again[0]["porosity"] == p["cell_porosities"][0]


def test_an_aim_denser_than_the_rolling_line_goes_back_to_the_friction_line():
    from sievepack.target import back_off_rolling
    friction = [{"deposition_friction_deg": d, "rolling_friction": 0.0, "arrival_set": [], "porosity": n}
                for d, n in ((0, 0.361), (20, 0.4075), (45, 0.4146))]
    rolling = [friction[-1], {"deposition_friction_deg": 45, "rolling_friction": 0.1, "arrival_set": [], "porosity": 0.4162}]
    chosen = {"control": "rolling_friction", "value": 0.086, "line": rolling, "calibration": friction + rolling[1:],
              "base_set": [], "arrival_set": ["material.rolling_friction=0.086"], "deposition_friction_deg": 45}
    backed, mu = back_off_rolling(chosen, 0.4091)  # the kind of case: the full run read 0.007 looser
    assert backed["control"] == "deposition_friction_deg" and backed["arrival_set"] == [] and 20 < mu < 45
    assert [p["deposition_friction_deg"] for p in backed["line"]] == [0, 20, 45]
    assert back_off_rolling(chosen, 0.415) is None  # on the rolling line: read off it
    assert back_off_rolling(chosen, 0.30) is None  # denser than the friction line reaches too
    assert back_off_rolling({**chosen, "control": "deposition_friction_deg"}, 0.4091) is None


# Targets at the edges of the small cell's reach, measured: mu_dep 0 / 20 / 45 deg read 0.361 / 0.408 / 0.415
# (45 deg: 3 replicate cells), and rolling resistance at 45 deg mu_r 0.1 / 0.3 / 1 / 3 / 10 reads 0.416 / 0.432 /
# 0.435 / 0.442 / 0.444. The default tolerance (0.005), so that "met" means near, not within a loose band.
EDGES = {"friction, bottom": (0.365, ["material.rolling_friction=0"]),
         "friction, top": (0.410, ["material.rolling_friction=0"]),
         "rolling, bottom": (0.416, []),
         "rolling, top": (0.440, [])}


@pytest.mark.solver
@pytest.mark.parametrize("edge", list(EDGES))
@pytest.mark.xdist_group("calibration")  # the cells calibration_home holds are shared
def test_a_target_near_either_end_of_the_reach_is_met(edge, tmp_path, monkeypatch, calibration_home):
    porosity, sets = EDGES[edge]
    monkeypatch.setenv("SIEVEPACK_WORK", str(calibration_home))
    assert _targeted("lammps", sets + ["target.tolerance=0.005", f"target.porosity={porosity}"], tmp_path / "t") == 0
    t = json.loads((tmp_path / "t" / "metrics.json").read_text())["target"]
    assert t["met"] and abs(t["achieved_porosity"] - porosity) <= t["uncertainty"] + 0.005
    rolled = [c["rolling_friction"] for c in t["calibration"] if c["rolling_friction"]]
    if sets:  # the scene fixes mu_r: no rolling cell, and the friction line alone
        assert not rolled and t["rolling_friction"] == 0 and t["controls"] == ["deposition friction"]
    else:  # past the friction line's top: rolling resistance, its line run only as far as the target needs
        assert "rolling resistance" in t["controls"] and rolled
        assert max(rolled) == (0.1 if edge == "rolling, bottom" else 3.0)


@pytest.mark.solver
@pytest.mark.xdist_group("calibration")  # the cells calibration_home holds are shared
def test_a_target_past_the_most_rolling_resistance_is_refused_after_mu_r_10(tmp_path, capsys, monkeypatch,
                                                                            calibration_home):
    monkeypatch.setenv("SIEVEPACK_WORK", str(calibration_home))
    assert _targeted("lammps", ["target.tolerance=0.005", "target.porosity=0.45"], tmp_path / "t") == 2
    err = capsys.readouterr().err.strip()
    assert len(err.splitlines()) == 1 and "even mu_r 10, the most material.rolling_friction allows" in err
    assert not (tmp_path / "t").exists()

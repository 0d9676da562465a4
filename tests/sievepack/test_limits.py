"""`sievepack limits`: the densest and loosest packings of a soil by this method, and D_r against them."""
import json

import pytest

from conftest import SMALL_SCENE
from sievepack import cells
from sievepack.cli import main
from sievepack.runner import run_scene
from sievepack.scene import load_scene, preset_overrides

# one worker for the module under pytest-xdist: the second test reuses the first's cells (limits_home)
pytestmark = [pytest.mark.solver, pytest.mark.xdist_group("limits")]

# The cells at the fast preset's step: what is tested here is the limits' machinery (bracketing, reuse,
# the lab match), not the step, and half the steps halve the module's time. Limits are kept per soil
# (grading and material), so later runs at any step read them.
FAST = preset_overrides("fast")
FAST_ARGS = [a for x in FAST for a in ("--set", x)]


@pytest.fixture(scope="module")
def limits_home(tmp_path_factory):
    """One runs/limits/ for the module: the second test reuses the first's cells, as a later call would."""
    return tmp_path_factory.mktemp("home")


def test_the_limits_bracket_a_deposit_of_the_soil_and_later_runs_read_them(tmp_path, monkeypatch, capsys, limits_home):
    monkeypatch.setenv("SIEVEPACK_WORK", str(limits_home))
    assert main(["limits", str(SMALL_SCENE)] + FAST_ARGS) == 0
    out = capsys.readouterr().out
    assert "not the ASTM D4253/D4254 laboratory limits" in out and "e_min = " in out and "e_max = " in out
    found = json.loads(next((limits_home / "runs" / "limits").glob("*/limits.json")).read_text())
    dense, loose = found["runs"]["dense"], found["runs"]["loose"]
    assert dense["void_ratio_uncertainty"] is not None and loose["void_ratio_uncertainty"] is not None
    assert found["e_min"] < found["e_max"]
    # the paper's material deposited as the scene does lies between the two, and its report says against what
    m = run_scene(SMALL_SCENE, ["box.sides=periodic", "box.width=0.16", "box.depth=0.16", "particles.count=600"] + FAST,
                  out=tmp_path / "r", progress=False, plots=False)
    state = m["density_state"]
    assert 0 <= state["relative_density"] <= 1 and "sievepack limits" in state["relative_density_source"]
    e = m["porosity_bulk"] / (1 - m["porosity_bulk"])
    assert found["e_min"] - dense["void_ratio_uncertainty"] <= e <= found["e_max"] + loose["void_ratio_uncertainty"]
    assert "sievepack limits" in (tmp_path / "r" / "report.md").read_text()


def test_limits_with_rolling_resistance_and_matched_to_the_laboratory(monkeypatch, capsys, limits_home):
    """Rolling resistance loosens the loosest packing; --match-lab finds the mu_r that makes it the lab's
    e_max, keeps it where a targeted run of the same soil with the same lab limits finds it."""
    tmp_path = limits_home
    monkeypatch.setenv("SIEVEPACK_WORK", str(tmp_path))
    assert main(["limits", str(SMALL_SCENE)] + FAST_ARGS) == 0
    assert "with rolling resistance mu_r 1" in capsys.readouterr().out
    found = json.loads(next((tmp_path / "runs" / "limits").glob("*/limits.json")).read_text())
    plain, rolled = found["e_max"], found["with_rolling"]["e_max"]
    assert rolled > plain + found["runs"]["loose"]["void_ratio_uncertainty"]  # a real loosening, not noise
    lab = {"e_min": round(found["e_min"], 3), "e_max": round((plain + rolled) / 2, 3)}
    sets = [f"material.e_min={lab['e_min']}", f"material.e_max={lab['e_max']}"]
    assert main(["limits", str(SMALL_SCENE), "--match-lab"] + [a for x in sets + FAST for a in ("--set", x)]) == 0
    assert "matched to the laboratory" in capsys.readouterr().out
    match = json.loads(next((tmp_path / "runs" / "limits").glob("*/lab-match.json")).read_text())
    assert 0 < match["rolling_friction"] < 1.0
    assert abs(match["method"]["e_max"] - lab["e_max"]) < 0.03  # interpolated, then measured on its own cell
    assert match["method"]["e_min"] >= found["e_min"] - found["runs"]["dense"]["void_ratio_uncertainty"]
    kept = cells.calibrated_rolling(load_scene(SMALL_SCENE, sets))
    assert kept["rolling_friction"] == match["rolling_friction"]
    assert cells.calibrated_rolling(load_scene(SMALL_SCENE, [])) is None  # no lab limits: nothing to match


def test_match_lab_without_laboratory_limits_is_refused(capsys):
    assert main(["limits", str(SMALL_SCENE), "--match-lab"]) == 2
    err = capsys.readouterr().err
    assert "--match-lab needs the laboratory's limits" in err and len(err.strip().splitlines()) == 1

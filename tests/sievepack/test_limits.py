"""`sievepack limits`: the densest and loosest packings of a soil by this method, and D_r against them."""
import json

import pytest

from conftest import SMALL_SCENE
from sievepack import cells, limits
from sievepack.cli import main
from sievepack.runner import run_scene

pytestmark = pytest.mark.solver


def test_the_limits_bracket_a_deposit_of_the_soil_and_later_runs_read_them(tmp_path, monkeypatch, capsys):
    monkeypatch.setattr(cells, "REPO", tmp_path)
    monkeypatch.setattr(limits, "REPO", tmp_path)
    assert main(["limits", str(SMALL_SCENE)]) == 0
    out = capsys.readouterr().out
    assert "not the ASTM D4253/D4254 laboratory limits" in out and "e_min = " in out and "e_max = " in out
    found = json.loads(next((tmp_path / "runs" / "limits").glob("*/limits.json")).read_text())
    dense, loose = found["runs"]["dense"], found["runs"]["loose"]
    assert dense["void_ratio_uncertainty"] is not None and loose["void_ratio_uncertainty"] is not None
    assert found["e_min"] < found["e_max"]
    # the paper's material deposited as the scene does lies between the two, and its report says against what
    m = run_scene(SMALL_SCENE, ["box.sides=periodic", "box.width=0.16", "box.depth=0.16", "particles.count=600"],
                  out=tmp_path / "r", progress=False)
    state = m["density_state"]
    assert 0 <= state["relative_density"] <= 1 and "sievepack limits" in state["relative_density_source"]
    e = m["porosity_bulk"] / (1 - m["porosity_bulk"])
    assert found["e_min"] - dense["void_ratio_uncertainty"] <= e <= found["e_max"] + loose["void_ratio_uncertainty"]
    assert "sievepack limits" in (tmp_path / "r" / "report.md").read_text()

"""The accuracy study's bookkeeping: means over seeds, spreads, errors against the reference point."""
import pytest

from sievepack import accuracy


def test_summary_errors_are_against_the_reference_point(monkeypatch):
    monkeypatch.setattr(accuracy, "SWEEPS", {"k": (None, "stop.check_every", [1, 2], 1, [])})
    rows = []
    for value, porosities in ((1, (0.40, 0.42)), (2, (0.45, 0.47))):
        for seed, p in enumerate(porosities):
            rows.append({"sweep": "k", "value": value, "seed": seed, "wall_s": value * 10.0, "steps": 100,
                         "particle_steps_per_s": 1e6, "stable": True, "porosity_paper": p, "porosity_core": None,
                         "coordination_mean": 5.0, "grading_error_pp": None, "dt": 1e-5})
    rows.append({"sweep": "k", "value": 2, "seed": 9, "failed": "blew up", "stable": False,
                 **{k: None for k in ("wall_s", "steps", "particle_steps_per_s", "dt") + accuracy.METRICS}})
    summary = {r["value"]: r for r in accuracy.summarise(rows)}
    assert summary[1]["reference"] and summary[1]["porosity_paper_error"] == pytest.approx(0)
    assert summary[2]["porosity_paper"] == pytest.approx(0.46)
    assert summary[2]["porosity_paper_spread"] == pytest.approx(0.01)
    assert summary[2]["porosity_paper_error"] == pytest.approx(0.05)
    assert summary[2]["stable"] is False and "blew up" in summary[2]["failed"]

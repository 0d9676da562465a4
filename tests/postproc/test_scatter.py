"""The like specimen a run's seed scatter is taken from."""
import json

import pytest

from postproc.analyze import LIKE_SPECIMENS
from postproc.report import headline
from postproc.scatter import like_specimen, prediction_half_width, seed_scatter, specimen_kind

ROWS = [{"title": "mono walled", "sides": "walled", "grading": "mono", "core_depth_dmax": 9.0, "seeds": 8,
         "seed_std": 0.001, "one_run_factor": 3.3},
        {"title": "thin graded cell", "sides": "periodic", "grading": "graded", "core_depth_dmax": 0.75, "seeds": 8,
         "seed_std": 0.0047, "one_run_factor": None},
        {"title": "demo", "sides": "periodic", "grading": "graded", "core_depth_dmax": 1.25, "seeds": 8,
         "seed_std": 0.0025, "one_run_factor": 2.9}]


def test_a_run_is_matched_by_its_sides_its_grading_then_the_nearest_core_depth():
    assert specimen_kind(True, [0.01, 0.0102]) == {"sides": "periodic", "grading": "mono"}
    assert specimen_kind(False, [0.0002, 0.0022]) == {"sides": "walled", "grading": "graded"}
    graded = {"sides": "periodic", "grading": "graded"}
    assert like_specimen(graded, 1.1, ROWS)["title"] == "demo"
    assert like_specimen(graded, 0.8, ROWS)["title"] == "thin graded cell"
    assert like_specimen(graded, 40.0, ROWS)["title"] == "demo"  # far off, but the nearest there is
    assert like_specimen({"sides": "walled", "grading": "graded"}, 3.0, ROWS) is None  # none of its kind


def test_one_run_s_interval_about_the_seeds_mean_is_wider_than_the_seeds_standard_deviation():
    # t(0.975, 7) = 2.365 and sqrt(1 + 1/8) = 1.061: one run falls within 2.51 s of the mean of 8, 95 % of the time
    assert prediction_half_width(0.002, 8) == pytest.approx(0.002 * 2.3646 * 1.0607, rel=1e-3)
    assert prediction_half_width(0.002, 3) > prediction_half_width(0.002, 8)
    s = seed_scatter(ROWS[2])
    assert s["specimen"] == "demo" and s["seeds"] == 8 and s["half_width"] == pytest.approx(prediction_half_width(0.0025, 8))


def test_the_headline_gives_the_like_specimen_s_scatter_beside_the_run_s_own():
    base = {"n_particles": 7700, "coordination_mean": 4.5, "stability_ratio": 0.009, "porosity_bulk": 0.3264,
            "porosity_bulk_uncertainty": 0.0041, "porosity_bulk_seed_scatter": seed_scatter(ROWS[2])}
    assert "bulk porosity 0.326 +- 0.004 (95 %, this run; +- 0.006 over seeds of a like specimen; core box" in headline(base)


def test_the_shipped_table_has_every_specimen_of_the_interval_study_with_a_seed_scatter():
    rows = json.loads(LIKE_SPECIMENS.read_text())["specimens"]
    kinds = {(r["sides"], r["grading"]) for r in rows}
    assert {("walled", "mono"), ("periodic", "mono"), ("walled", "graded"), ("periodic", "graded")} <= kinds
    assert all(r["seeds"] >= 8 and r["seed_std"] > 0 and r["core_depth_dmax"] > 0 for r in rows)

"""Grading metrics for a table and for a specimen's diameters."""
import numpy as np
import pytest

from gsd.grading import grading_metrics, passing_curve
from gsd.sample import stratified_diameters
from gsd.table import load_table


def test_table2_d_values_are_log_interpolated(table2_path):
    g = grading_metrics(load_table(table2_path))
    s = load_table(table2_path).sizes_m
    assert g["D50"] == pytest.approx(s[4])  # 50 % passes #16 exactly
    assert g["D10"] == pytest.approx(np.sqrt(s[2] * s[3]))  # halfway between #50 and #30 on a log axis
    assert g["Cu"] == pytest.approx(g["D60"] / g["D10"])
    assert g["Cc"] == pytest.approx(g["D30"] ** 2 / (g["D10"] * g["D60"]))
    assert g["size_ratio"] == pytest.approx(s[6] / s[2])


def test_specimen_grading_tracks_its_target(table2_path):
    t = load_table(table2_path)
    d, _ = stratified_diameters(t, 50000, 3)
    g = grading_metrics(d, t.sizes_m)
    target = grading_metrics(t)
    assert g["D50"] == pytest.approx(target["D50"], rel=0.05)
    assert [s["passing_mass"] for s in g["sieves"]] == pytest.approx(list(t.passing_mass), abs=1.0)


def test_passing_curve_counts_strictly_smaller():
    pm, pn = passing_curve(np.array([1.0, 2.0]), np.array([1.0, 1.5, 2.0, 3.0]))
    assert list(pn) == [0, 50, 50, 100]
    assert pm[1] == pytest.approx(100 / 9)


def test_specimen_and_target_are_read_on_the_same_semilog_curve(table2_path):
    # A specimen passing exactly the table's percentages at its sieves reads the table's D_x, even
    # though inside an interval its own sphere-by-sphere curve is not the semi-log straight line.
    t = load_table(table2_path)
    d, _ = stratified_diameters(t, 200000, 5)
    g, target = grading_metrics(d, t.sizes_m), grading_metrics(t)
    assert g["D10"] == pytest.approx(target["D10"], rel=0.01)
    own_curve_d10 = grading_metrics(d)["D10"]  # the specimen's own curve: what the target used to be set against
    assert own_curve_d10 > 1.1 * target["D10"]


def test_d_x_below_the_finest_passing_sieve_is_not_read():
    from gsd.table import table_from_rows

    t = table_from_rows([[0.1, 20.0], [1.0, 100.0]], "fines", units="mm")
    g = grading_metrics(t)
    assert g["D10"] is None and g["Cu"] is None and g["D30"] is not None

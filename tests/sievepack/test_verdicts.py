"""Verdicts on the paper's figures: printed values against seeds, stated trends against a fitted slope."""
import numpy as np
import pytest

from sievepack.studies import verdicts as V


def test_a_printed_value_is_within_the_spread_when_a_seed_of_ours_could_fall_there():
    v = V.printed_value([0.416, 0.418, 0.414], 0.418)
    assert v["mean"] == pytest.approx(0.416) and v["difference"] == pytest.approx(-0.002)
    assert v["within_spread"] and v["interval_95"] == pytest.approx(4.303 * 0.002 / 3 ** 0.5, rel=1e-3)
    assert V.printed_value([0.416, 0.418, 0.414], 0.43)["within_spread"] is False
    assert V.printed_value([0.416], 0.418)["within_spread"] is None  # one seed: no spread to judge by
    assert V.printed_value([], 0.418)["mean"] is None


def test_a_trend_is_reproduced_opposite_or_not_resolved_by_its_slopes_interval():
    rng = np.random.default_rng(1)
    x = np.repeat([1, 2, 5, 10, 20], 3).astype(float)
    rising = 0.36 + 0.0015 * x + rng.normal(0, 0.002, x.size)
    assert V.trend(x, rising, "rises")["verdict"] == "reproduced"
    assert V.trend(x, rising, "falls")["verdict"] == "opposite"
    flat = 0.36 + rng.normal(0, 0.002, x.size)
    t = V.trend(x, flat, "rises")
    assert t["verdict"] == "not resolved" and abs(t["slope"]) < t["interval_95"]
    # on a log axis the slope is per decade
    n = np.repeat([1000, 10000], 3).astype(float)
    y = np.repeat([0.40, 0.38], 3) + np.array([0.001, -0.001, 0] * 2)
    assert V.trend(n, y, "falls", log_x=True)["slope"] == pytest.approx(-0.02)
    assert V.trend([1, 1, 1], [0.3, 0.31, 0.32], "rises")["verdict"] == "not measured"
    with pytest.raises(ValueError):
        V.trend(x, rising, "up")


def test_an_rdf_peak_is_where_the_paper_finds_it_within_a_twentieth_of_a_diameter():
    assert V.peak_position([1.73, 1.74, 1.72], 1.732)["verdict"] == "reproduced"
    assert V.peak_position([1.80, 1.82], 1.732)["verdict"] == "not reproduced"


def test_a_change_slows_when_its_second_step_is_smaller_in_the_first_steps_direction():
    jitter = np.array([0.001, -0.001, 0.0])
    levelling = V.slows(0.40 + jitter, 0.38 + jitter, 0.378 + jitter)  # falls 0.02, then 0.002
    assert levelling["steps"] == pytest.approx((-0.02, -0.002))
    assert levelling["slowing"] == pytest.approx(0.018) and levelling["verdict"] == "reproduced"
    # the pooled interval: t(0.975, 6) s sqrt(1/3 + 4/3 + 1/3), s = 0.001
    assert levelling["interval_95"] == pytest.approx(2.447 * 0.001 * 2 ** 0.5, rel=1e-3)
    steady = V.slows(0.40 + jitter, 0.39 + jitter, 0.38 + jitter)
    assert steady["verdict"] == "not resolved" and abs(steady["slowing"]) < 1e-12
    assert V.slows(0.40 + jitter, 0.399 + jitter, 0.37 + jitter)["verdict"] == "opposite"  # it speeds up
    assert V.slows([0.4, 0.41], [], [0.38])["verdict"] == "not measured"


def test_a_slope_shrinks_when_the_later_one_is_smaller_beyond_both_intervals():
    x = np.repeat([0.8, 0.6, 0.5], 3)
    noise = np.tile([0.001, -0.001, 0.0], 3)
    steep = V.trend(x, 0.30 + 0.05 * x + noise, "rises")
    shallow = V.trend(x, 0.30 + 0.01 * x + noise, "rises")
    k = V.slope_shrinks(steep, shallow)
    assert k["shrink"] == pytest.approx(0.04, abs=1e-3) and k["verdict"] == "reproduced"
    assert V.slope_shrinks(shallow, steep)["verdict"] == "opposite"
    assert V.slope_shrinks(steep, steep)["verdict"] == "not resolved"
    assert V.slope_shrinks(steep, V.trend([], [], "rises"))["verdict"] == "not measured"


def test_a_step_turned_back_is_a_slowing_only_while_it_is_the_smaller():
    jitter = np.array([0.001, -0.001, 0.0])
    back_a_little = V.slows(0.40 + jitter, 0.38 + jitter, 0.382 + jitter)
    assert back_a_little["slowing"] == pytest.approx(0.018) and back_a_little["verdict"] == "reproduced"
    # turned back, the slowing is the ends' difference: its interval has no middle term
    assert back_a_little["interval_95"] == pytest.approx(2.447 * 0.001 * (2 / 3) ** 0.5, rel=1e-3)
    back_further = V.slows(0.40 + jitter, 0.39 + jitter, 0.42 + jitter)
    assert back_further["slowing"] == pytest.approx(-0.02) and back_further["verdict"] == "opposite"

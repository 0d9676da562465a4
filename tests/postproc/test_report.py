"""The run report quotes metrics.json, and its warning box fires on what it names."""
import json
import re

import pytest

from postproc.report import fmt, warnings_for

ROW = re.compile(r"^\| [^|]+ \| `([^`]+)` \| ([^|]+) \|")


def lookup(metrics, key):
    value = metrics
    for part in re.findall(r"[^.\[\]]+", key):
        value = value[int(part)] if isinstance(value, list) else value.get(part)
        if value is None:  # a metric this specimen has none of (the report prints '-')
            return None
    return value


@pytest.mark.solver
def test_report_quotes_the_same_numbers_as_metrics_json(small_run):
    out, _ = small_run
    metrics = json.loads((out / "metrics.json").read_text())
    text = (out / "report.md").read_text()
    rows = [ROW.match(line).groups() for line in text.splitlines() if ROW.match(line)]
    assert len(rows) >= 20
    keys = {k for k, _ in rows}
    assert {"porosity_paper", "porosity_core", "coordination_mean", "stability_ratio", "wall_s"} <= keys
    for key, shown in rows:
        value = lookup(metrics, key)
        if isinstance(value, dict):  # the RDF rows quote r/d of the peak in their value column
            value = value["r_over_d"]
        if value is None and shown.strip() == "n/a":  # not applicable to this specimen: the row says why
            assert "not applicable:" in next(line for line in text.splitlines() if f"`{key}`" in line), key
            continue
        assert shown.strip() == fmt(value), key
    for picture in re.findall(r"!\[[^]]*\]\(([^)]+)\)", text):
        assert (out / picture).exists(), picture
    assert metrics["report"].endswith("report.md")


def test_warning_box_rules():
    calm = {"stable": True, "rattler_fraction": 0.01, "h_ave_m": 0.2, "d_mean_m": 0.02, "porosity_core": 0.4,
            "stability_ratio": 0.005, "stability_ratio_recomputed": 0.005, "dt": 1e-5, "dt_critical": 1e-4}
    assert warnings_for(calm, {"dt_check_fraction": 0.2}) == []
    odd = dict(calm, rattler_fraction=0.2, spheres_without_contact=2, h_ave_m=0.05, insertion_warnings=["WARNING: Less insertions"],
               n_particles=300, n_requested=300, timestep_warnings=["WARNING: time step too large"],
               stable=False, problem="not stable after 1000 steps")
    text = " | ".join(warnings_for(odd, {"dt_check_fraction": 0.2}))
    for phrase in ("not stable", "fewer spheres than asked", "20.0 % of the spheres are rattlers",
                   "2.5 mean diameters deep", "time step: WARNING", "2 sphere(s) touch nothing"):
        assert phrase in text


def test_fmt():
    assert fmt(None) == "-" and fmt(float("nan")) == "-"
    assert fmt(True) == "yes" and fmt(12) == "12" and fmt(0.123456) == "0.1235"

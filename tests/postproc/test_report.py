"""The run report quotes metrics.json, and its warning box fires on what it names."""
import json
import re

import numpy as np
import pytest

from postproc.report import loose_classes, rattler_warning, fmt, warnings_for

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


def test_a_grading_worse_than_its_counts_allow_is_a_warning():
    ok = {"grading_max_deviation_pp": 0.7, "gsd": {"bound_at_sieves_pp": 0.73}}
    bad = {"grading_max_deviation_pp": 2.0, "gsd": {"bound_at_sieves_pp": 0.73}}
    assert not any("class counts allow" in w for w in warnings_for(ok, None))
    assert any("more than the 0.73 pp its class counts allow" in w for w in warnings_for(bad, None))


def test_a_partly_crystalline_core_is_a_warning():
    from postproc.order import order_metrics

    base = np.array([[0, 0, 0], [0.5, 0.5, 0], [0.5, 0, 0.5], [0, 0.5, 0.5]])
    pts = np.array([np.array([i, j, k]) + b for i in range(6) for j in range(6) for k in range(6) for b in base])
    order = order_metrics(pts, np.full(len(pts), 1 / np.sqrt(8)), core_box=((1, 4), (1, 4), (1, 4)))
    assert any("partly crystalline" in w for w in warnings_for({"order": order}, None))


def test_warning_box_rules():
    calm = {"stable": True, "rattler_fraction": 0.01, "h_ave_m": 0.2, "d_mean_m": 0.02, "porosity_core": 0.4,
            "stability_ratio": 0.005, "stability_ratio_recomputed": 0.005, "dt": 1e-5, "dt_critical": 1e-4}
    assert warnings_for(calm, {"dt_check_fraction": 0.2}) == []
    odd = dict(calm, rattler_fraction=0.2, spheres_without_contact=3, spheres_in_flight=2, h_ave_m=0.05,
               n_particles=300, n_requested=300, timestep_warnings=["WARNING: time step too large"],
               stable=False, problem="not stable after 1000 steps")
    text = " | ".join(warnings_for(odd, {"dt_check_fraction": 0.2}))
    for phrase in ("not stable", "20.0 % of the spheres are rattlers",
                   "2.5 mean diameters deep", "time step: WARNING", "2 sphere(s) above the bed's surface touch nothing"):
        assert phrase in text
    # light spheres in flight that cannot move the porosity's third decimal once landed are counted, not warned about
    assert not any("touch nothing" in w for w in warnings_for(dict(calm, spheres_in_flight=21,
                                                                   in_flight_mass_fraction=4e-4), None))
    assert any("(0.2 % of the solid mass)" in w for w in warnings_for(dict(calm, spheres_in_flight=21,
                                                                         in_flight_mass_fraction=2e-3), None))
    # a sphere caged in a pore touches nothing too, but is no flight
    assert not any("touch nothing" in w for w in warnings_for(dict(calm, spheres_without_contact=3,
                                                                   spheres_in_flight=0), None))


def _graded(rattler_fractions, mass_fractions):
    rows = [{"class": k + 1, "radius_m": 0.001 * (k + 1), "n": 10, "rattler_fraction": f, "mass_fraction": m}
            for k, (f, m) in enumerate(zip(rattler_fractions, mass_fractions))]
    mass = sum(f * m for f, m in zip(rattler_fractions, mass_fractions))
    return {"rattlers_by_class": rows, "rattler_mass_fraction": mass, "rattler_fraction": 0.5}


def test_loose_fines_in_a_graded_soil_are_named_not_flagged():
    # half the spheres rattle, all of them fines with 2 % of the mass: physical, no warning
    light = _graded([0.9, 0.1, 0.0], [0.02, 0.18, 0.8])
    assert rattler_warning(light) is None
    assert "1 (r 0.001 m)" in loose_classes(light)
    # rattlers with 30 % of the mass are a skeleton that does not carry its load
    heavy = _graded([0.9, 0.6, 0.0], [0.1, 0.4, 0.5])
    text = rattler_warning(heavy)
    assert text.startswith("rattlers hold 33.0 % of the solid mass") and "class 2 (r 0.002 m, 60 %)" in text
    assert "class 3" not in text


def test_fmt():
    assert fmt(None) == "-" and fmt(float("nan")) == "-"
    assert fmt(True) == "yes" and fmt(12) == "12" and fmt(0.123456) == "0.1235"


def test_a_scene_that_departs_from_the_paper_says_what_it_trades():
    from postproc.report import trades

    assert trades({"gsd": {"scale": 1.0}, "material": {"youngs_modulus": 15e6}, "insertion": {"release": "fixed"},
                   "box": {"sides": "walls"}}) == []
    text = " | ".join(trades({"gsd": {"scale": 20.0}, "material": {"youngs_modulus": 1.3e8},
                              "insertion": {"release": "above_bed"}, "box": {"sides": "periodic"}}))
    for phrase in ("sizes x20", "4.5x fewer steps", "8.67x the paper's 15 MPa: 2.94x more steps",
                   "released on the bed", "periodic sides"):
        assert phrase in text
    fast = " | ".join(trades({"time": {"dt_fraction": 0.2}}))
    assert "time step 0.2 of the critical one (`time.dt_fraction`), 2x the paper's 0.1: 2x fewer steps" in fast
    assert trades({"time": {"dt_fraction": 0.1}}) == [] and trades({"time": {"dt_fraction": 0.2, "dt": 1e-5}}) == []
    # the knobs a scene may turn from the paper's: listed only when turned
    assert trades({"gsd": {"classes": None}, "stop": {"stability_ratio": 0.01}, "material": {"damping": 0.2}}) == []
    (k,) = trades({"gsd": {"classes": 4}})
    (sc,) = trades({"stop": {"stability_ratio": 0.05}})
    (damp,) = trades({"material": {"damping": 0.3}})
    assert k.startswith("4 size classes (`gsd.classes`)") and "not yet measured on LAMMPS" in k
    assert sc.startswith("S_c threshold 0.05 (`stop.stability_ratio`), 5x the paper's 0.01")
    assert damp.startswith("local damping 0.3 (`material.damping`), not the paper's 0.2: more energy taken")


def test_forces_only_damping_is_a_trade_of_liggghts_alone():
    from postproc.report import trades

    def scene(engine, model="local"):
        return {"engine": {"name": engine}, "material": {"damping_model": model, "damping": 0.2}}
    assert any("forces only" in t for t in trades(scene("liggghts")))
    assert not trades(scene("lammps")) and not trades(scene("liggghts", "restitution"))


def test_a_trade_quotes_what_the_accuracy_study_measured_of_it():
    from postproc.report import trades

    scene = {"gsd": {"scale": 20.0}, "material": {"youngs_modulus": 1.5e8}, "box": {"sides": "periodic"}}
    assert all("not yet measured" in t for t in trades(scene) if not t.startswith("periodic")) and trades(scene)
    effect = {"point": "scale10", "set": "gsd.scale=10", "seeds": 3, "time_ratio": 0.7, "specimen": "graded",
              "engine": "lammps", "porosity_bulk": {"difference": 0.004, "spread_default": 0.002, "spread_point": 0.003}}
    measured = {"specimens": {"graded": "Table 2 x20"}, "trades": {"gsd.scale": {"lammps": effect}}}
    text = " | ".join(trades(scene, measured))
    assert "against `gsd.scale=10` (3 seeds, on LAMMPS, Table 2 x20, docs/accuracy.md), the trade changes core " \
           "porosity by +0.004 (seed spread 0.003), for 0.70x its wall time" in text
    assert "stiffer still: its effect on the packing is not yet measured on LAMMPS, this scene's engine " \
           "(`make study-accuracy` measures it)" in text
    # with its interval where the study gives one; a trade measured on the other engine is not quoted
    effect["porosity_bulk"]["interval_95"] = 0.0051
    assert "core porosity by +0.004 +- 0.005 (95 %) (seed spread 0.003)" in " | ".join(trades(scene, measured))
    measured["trades"]["gsd.scale"] = {"liggghts": {**effect, "engine": "liggghts"}}
    text = " | ".join(trades(scene, measured))
    assert "+0.004" not in text and "measured only on LIGGGHTS, not on LAMMPS, this scene's engine" in text
    # and with no point on this engine to run, it says so rather than send the user to a study that will not
    assert "(no point of studies/accuracy.toml measures it on LAMMPS;" in text
    measured["commands"] = {"gsd.scale": {"lammps": "python -m sievepack.studies.accuracy --point demo/scale10"}}
    assert "(`python -m sievepack.studies.accuracy --point demo/scale10` measures it;" in " | ".join(trades(scene, measured))
    assert "+0.004" in " | ".join(trades({**scene, "engine": {"name": "liggghts"}}, measured))
    # a trade not measured names the command that measures it, where the study file gives one
    measured["commands"] = {"stiffness": {"lammps": "python -m sievepack.studies.accuracy --point demo/E4.5e8"}}
    assert "stiffer still: its effect on the packing is not yet measured on LAMMPS, this scene's engine " \
           "(`python -m sievepack.studies.accuracy --point demo/E4.5e8` measures it)" in " | ".join(trades(scene, measured))
    # a knob's trade names both points' overrides; the scale's finer step is quoted beside the first
    knob = {**effect, "set": "time.dt_fraction=0.2", "trading_set": "time.dt_fraction=0.2 gsd.classes=4"}
    (line,) = trades({"gsd": {"classes": 4}}, {"specimens": {}, "trades": {"size classes": {"lammps": knob}}})
    assert "measured as `time.dt_fraction=0.2 gsd.classes=4` against `time.dt_fraction=0.2` (3 seeds" in line
    both = {"gsd.scale": {"lammps": effect}, "gsd.scale x5": {"lammps": {**effect, "set": "gsd.scale=5"}}}
    (line,) = trades({"gsd": {"scale": 20.0}}, {"specimens": {}, "trades": both})
    assert "; finer still: measured against `gsd.scale=5`" in line
    # the same trade on another specimen, beside the one quoted
    effect["also"] = [{"specimen": "demo", "point": "walls", "against": "dt0.2", "seeds": 1,
                       "porosity_bulk": {"difference": -0.013, "spread_default": None, "spread_point": None}}]
    line = " | ".join(trades(scene, {"specimens": {"demo": "the demo's cell"}, "trades": {"gsd.scale": {"lammps": effect}}}))
    assert "0.70x its wall time; on the demo's cell (1 seed), core porosity by -0.013" in line
    # a periodic scene quotes the period's width beside its sides, where the width is measured on its engine
    assert "a period twice as wide" not in line
    wide = {**effect, "set": "time.dt_fraction=0.2 box.width=0.4", "trading_set": "time.dt_fraction=0.2"}
    line = " | ".join(trades(scene, {"specimens": {}, "trades": {"cell width": {"lammps": wide}}}))
    assert "a period twice as wide (4.1 d_max against 2.1): measured as `time.dt_fraction=0.2` against " \
           "`time.dt_fraction=0.2 box.width=0.4`" in line


def test_the_report_says_which_measured_size_effects_apply():
    from postproc.report import size_effects

    cell = {"box": {"sides": "periodic"}, "insertion": {"release": "above_bed"}, "particles": {"count": 7000}}
    bed = {"footprint_m": [[0, 0.2], [0, 0.2]], "h_ave_m": 0.6, "bed_depth_dmax": 6.3}  # d_max 0.095 m
    (line,) = size_effects(cell, bed)
    assert line.startswith("periodic cell 2.1 d_max wide") and "not measured on lammps" in line
    (line,) = size_effects(cell, bed, {"trades": {"cell width": {"lammps": {}}}})
    assert "twice as wide, measured on Table 2, is quoted under What this scene trades" in line
    thin = {"box": {"sides": "walls"}, "insertion": {"release": "fixed"}, "particles": {"count": 2000}}
    (line,) = size_effects(thin, bed)
    assert "does not converge" in line and "N 2000 is in the regime the study found biased" in line
    assert any("regime the accuracy study found biased" in w
               for w in warnings_for({}, {"ins": {"release": "fixed"}, "n": 2000}))
    assert not any("biased" in w for w in warnings_for({}, {"ins": {"release": "fixed"}, "n": 5000}))


def test_a_trade_is_listed_as_what_it_changes_then_each_measurement_of_it():
    from postproc.report import trade_lines
    text = ("sizes x20 (`gsd.scale`): fewer steps; finer sizes: measured as `a` against `b` (6 seeds; docs), the trade "
            "changes it; finer still: its effect on the packing is not yet measured on LAMMPS (`x` measures it)")
    lines = trade_lines(text)
    assert lines == ["- sizes x20 (`gsd.scale`): fewer steps",
                     "  - finer sizes: measured as `a` against `b` (6 seeds; docs), the trade changes it",
                     "  - finer still: its effect on the packing is not yet measured on LAMMPS (`x` measures it)"]
    assert trade_lines("a claim with nothing measured") == ["- a claim with nothing measured"]


def test_what_a_scene_trades_is_a_table_of_a_row_per_measured_comparison():
    from postproc.report import trade_table
    measured = {"trades": {"cell width": {"lammps": {
        "set": "box.width=0.4", "specimen": "demo", "seeds": 6, "work_ratio": 0.24,
        "porosity_bulk": {"difference": 0.0078, "interval_95": 0.0041},
        "coordination_mean": {"difference": 0.0027, "interval_95": 0.043}}}}}
    lines = trade_table({"box": {"sides": "periodic"}}, measured)
    rows = [ln for ln in lines if ln.startswith("| ") and not ln.startswith("| the scene")]
    assert rows[0].startswith("| periodic sides, where the paper has frictionless walls | walls | - | not measured on LAMMPS")
    assert rows[1] == ("|  | a period twice as wide (4.1 d_max against 2.1) (`box.width=0.4`) | demo | +0.008 +- 0.004 | "
                       "+0.00 +- 0.04 | 6 | 0.24x |")
    assert any(ln.startswith("- periodic sides, where the paper has frictionless walls: no wall layers") for ln in lines)
    # the wider period is shown only where measured; a paper scene trades nothing
    assert len([ln for ln in trade_table({"box": {"sides": "periodic"}}, None) if ln.startswith("| periodic")]) == 1
    assert trade_table({}, measured) == []

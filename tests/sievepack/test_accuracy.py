"""The accuracy study's bookkeeping: the study file, means over seeds, spreads, errors against the reference."""
import pytest

from sievepack.studies import accuracy, records
from sievepack.errors import SievepackError
from sievepack.plan import deck_plan
from sievepack.scene import load_scene, preset_overrides


def _row(point, seed, porosity, wall=10.0, failed=""):
    return {"specimen": "base", "point": point, "knob": point, "seed": seed, "stable": not failed, "failed": failed,
            "wall_s": wall, "steps": 100, "n_particles": 5000, "porosity_bulk": porosity}


def _study(points=("reference", "default", "dt0.2"), references=None):
    refs = references or {}
    return {"metrics": ["porosity_bulk"], "shown": [], "seeds": [1, 2],
            "specimens": {"base": {"scene": None, "set": []}},
            "points": [{"specimen": "base", "name": p, "knob": p, "set": [], "reference": refs.get(p, "reference"),
                        "baseline": "default"} for p in points]}


def test_errors_are_against_the_specimens_reference_and_failures_do_not_count():
    rows = [_row("reference", 1, 0.40, 20.0), _row("reference", 2, 0.42, 20.0),
            _row("default", 1, 0.45), _row("default", 2, 0.47),
            _row("dt0.2", 1, None, failed="blew up")]
    s = {r["point"]: r for r in accuracy.summarise(_study(), rows)}
    assert s["reference"]["porosity_bulk_error"] == pytest.approx(0)
    assert s["default"]["porosity_bulk"] == pytest.approx(0.46)
    assert s["default"]["porosity_bulk_spread"] == pytest.approx(0.01)
    assert s["default"]["porosity_bulk_error"] == pytest.approx(0.05)
    assert s["default"]["time_vs_reference"] == pytest.approx(0.5)
    assert s["dt0.2"]["seeds_done"] == 0 and s["dt0.2"]["porosity_bulk"] is None and "blew up" in s["dt0.2"]["failed"]


def test_a_point_is_measured_against_the_reference_it_names():
    # a LIGGGHTS knob against the LIGGGHTS reference, so the engine's difference is not counted as the knob's
    rows = [_row("reference", 1, 0.40), _row("reference-liggghts", 1, 0.37), _row("E0.3", 1, 0.36)]
    s = {r["point"]: r for r in accuracy.summarise(
        _study(("reference", "default", "reference-liggghts", "E0.3"),
               {"reference-liggghts": "reference-liggghts", "E0.3": "reference-liggghts"}), rows)}
    assert s["E0.3"]["porosity_bulk_error"] == pytest.approx(0.01)
    assert s["reference-liggghts"]["porosity_bulk_error"] == pytest.approx(0)


def test_the_study_file_loads_and_every_point_is_a_valid_scene():
    for scale in ("full", "quick"):
        study = accuracy.load(accuracy.STUDY, scale)
        assert {p["name"] for p in study["points"]} >= {"reference", "default"}
        for p in study["points"]:
            spec = study["specimens"][p["specimen"]]
            # the plan raises on a key the schema does not know and on a scene the impact check refuses
            deck_plan(load_scene(spec["scene"], spec["set"] + p["set"]))
    assert len(accuracy.load(accuracy.STUDY, "full")["seeds"]) >= 3


def test_a_point_runs_its_own_seeds_else_its_specimens_and_quick_runs_one(tmp_path):
    study = tmp_path / "s.toml"
    study.write_text('[study]\nseeds = [1, 2, 3]\nmetrics = ["porosity_bulk"]\n'
                     '[specimens.a]\nscene = ""\nseeds = [1, 2, 3, 4, 5, 6]\n[specimens.b]\nscene = ""\n'
                     + "".join(f'[[points]]\nspecimen = "{sp}"\nname = "{n}"\nknob = "k"\n' + extra
                               for sp, n, extra in [("a", "reference", "seeds = [1, 2]\n"), ("a", "default", ""),
                                                    ("b", "reference", ""), ("b", "default", "")])
                     + '[quick]\nseeds = [1]\n[quick.points]\n"a/default" = ["particles.count=99"]\n'
                     'default = ["particles.count=77"]\n')
    full = {(p["specimen"], p["name"]): p for p in accuracy.load(study)["points"]}
    assert full["a", "reference"]["seeds"] == [1, 2] and full["a", "default"]["seeds"] == [1, 2, 3, 4, 5, 6]
    assert full["b", "default"]["seeds"] == [1, 2, 3]
    quick = {(p["specimen"], p["name"]): p for p in accuracy.load(study, "quick")["points"]}
    assert all(p["seeds"] == [1] for p in quick.values())
    assert quick["a", "default"]["set"] == ["particles.count=99"] and quick["b", "default"]["set"] == ["particles.count=77"]


def test_a_preset_is_measured_by_a_point_that_sets_exactly_its_overrides(tmp_path):
    text = accuracy.STUDY.read_text().replace('set = ["time.dt_fraction=0.2", "stop.stability_ratio=0.01"]',
                                             'set = ["time.dt_fraction=0.3"]', 1)
    bad = tmp_path / "accuracy.toml"
    bad.write_text(text.replace('"../scenes/', f'"{accuracy.STUDY.parent.parent}/scenes/'))
    with pytest.raises(SievepackError, match="measures preset fast"):
        accuracy.load(bad)


def test_presets_are_overrides_and_an_unknown_one_names_the_choices():
    assert "time.dt_fraction=0.2" in preset_overrides("fast")
    assert load_scene(None, preset_overrides("fast"))["time"]["dt_fraction"] == 0.2
    with pytest.raises(SievepackError, match=r"--preset turbo: no such preset \(one of: fast, paper\)"):
        preset_overrides("turbo")


def test_the_report_marks_points_not_yet_run_and_prints_no_machine_path(tmp_path):
    study = accuracy.load(accuracy.STUDY, "quick")
    ref, default = study["points"][0], study["points"][1]
    rows = [accuracy._row(study, ref, 1, {"stable": True, "wall_s": 3.0, "porosity_bulk": 0.4}),
            accuracy._row(study, default, 1, {"stable": False, "failed": f"{accuracy.REPO}/scenes/x.toml: broken"})]
    accuracy.write_report(study, accuracy.summarise(study, rows), tmp_path, None)
    text = (tmp_path / "accuracy.md").read_text()
    assert "not yet run" in text and "failed: scenes/x.toml: broken" in text
    assert str(accuracy.REPO) not in text


def test_a_metric_that_does_not_apply_is_reported_na_with_its_reason(tmp_path):
    study = accuracy.load(accuracy.STUDY, "quick")
    ref, default = (next(p for p in study["points"] if (p["specimen"], p["name"]) == ("base", n))
                    for n in ("reference", "default"))
    why = "no bulk value: the core box holds 0.14 d_max^3, under 1; walls need 6 d_max: a reason with ': ' and '; '"
    rows = [accuracy._row(study, ref, 1, {"stable": True, "wall_s": 3.0, "porosity_bulk": 0.4}),
            accuracy._row(study, default, 1, {"stable": True, "wall_s": 2.0, "porosity_bulk": None,
                                              "porosity_bulk_note": why,
                                              "order": {"solid_fraction_core": None, "core_note": "no core box"},
                                              "voronoi": {"porosity_cells": None}}),  # null, and no note said why
            # a record from before notes were kept: the other seed's reason stands for the point
            {**accuracy._row(study, default, 2, {"stable": True, "wall_s": 2.0}), "notes": {}}]
    summary = {r["point"]: r for r in accuracy.summarise(study, rows) if r["specimen"] == "base"}
    na = summary[default["name"]]["not_applicable"]
    assert na["porosity_bulk"] == why and na["order.solid_fraction_core"] == "no core box"
    assert na["voronoi.porosity_cells"] == "no reason recorded"
    accuracy.write_report(study, list(summary.values()), tmp_path, None)
    text = (tmp_path / "accuracy.md").read_text()
    assert f"- core porosity, {default['name']}: {why}" in text
    assert f"- solid-like fraction, {default['name']}: no core box" in text


def test_a_run_record_stands_for_a_run_only_while_its_scene_and_deck_are_unchanged(tmp_path):
    # runs/ is not committed, so a fresh clone reuses a finished run through its record alone
    from sievepack.deck import render_scene

    study = accuracy.load(accuracy.STUDY, "quick")
    point = next(p for p in study["points"] if p["specimen"] == "base" and p["name"] == "default")
    out = render_scene(None, accuracy._overrides(study, point, 1), out=tmp_path / "run")
    rec = records.new_record(out, row={"point": "default"})
    assert str(tmp_path) not in rec["scene"]  # no machine's path in a committed record
    assert accuracy._still_valid(study, point, 1, rec)
    assert not accuracy._still_valid(study, point, 2, rec)  # another seed is another run
    other = {**point, "set": point["set"] + ["time.dt_fraction=0.07"]}
    assert not accuracy._still_valid(study, other, 1, rec)
    assert not accuracy._still_valid(study, point, 1, {**rec, "deck_sha256": "0" * 64})  # the deck changed
    # a comment in the deck changes no physics
    deck = (out / "in.deposit").read_text()
    assert records.deck_digest(deck) == records.deck_digest("# a new comment\n" + deck.replace("\n", "\n\n", 3))
    assert records.deck_digest(deck) != records.deck_digest(deck.replace("run", "run ", 1) + "run 1\n")


def test_a_record_of_an_earlier_deck_is_kept_and_shown_marked_but_never_reused(tmp_path, monkeypatch):
    # A deck change (a new command, say) makes every record of the scene stale at once: the study reruns
    # them, but until it has, the reports show them marked and no file loses them.
    from sievepack.deck import render_scene

    study = accuracy.load(accuracy.STUDY, "quick")
    monkeypatch.setattr(accuracy, "run_dir", lambda st, p, s: tmp_path / "none" / f"{p['name']}-{s}")
    point = next(p for p in study["points"] if p["specimen"] == "base" and p["name"] == "default")
    out = render_scene(None, accuracy._overrides(study, point, 1), out=tmp_path / "run")
    rec = records.new_record(out, row=_row("default", 1, 0.36))
    earlier = {**rec, "deck_sha256": "0" * 64}
    scene = accuracy._scene(study, point, 1)
    assert records.superseded(earlier, scene) and not records.still_valid(earlier, scene)
    assert not records.superseded(rec, scene)  # the deck it would render now: valid, not superseded
    assert not records.superseded(earlier, accuracy._scene(study, point, 2))  # another seed is another scene
    key = accuracy.record_key(point, 1)
    rows, kept = accuracy.collect({**study, "points": [point]}, {key: earlier, "gone/point-s1": {"scene": ""}})
    assert [r["porosity_bulk"] for r in rows] == [0.36] and rows[0]["superseded"]
    assert kept[key] is earlier and "gone/point-s1" in kept  # nothing read is dropped
    summary = accuracy.summarise({**study, "points": [point]}, rows)
    assert summary[0]["superseded"] == 1
    assert not accuracy._still_valid(study, point, 1, earlier)  # so run_point reruns it


def test_a_trade_is_the_point_that_makes_it_against_the_point_that_undoes_it():
    def row(point, porosity, wall, baseline="default", engine="lammps", specimen="graded"):
        return {"specimen": specimen, "point": point, "baseline": baseline, "engine": engine, "set": point,
                "seeds_done": 2, "wall_s": wall, "porosity_bulk": porosity, "porosity_bulk_spread": 0.001,
                "order.solid_fraction_core": None, "coordination_mean": None}

    summary = [row("default", 0.343, 400.0), row("liggghts", 0.331, 560.0, engine="liggghts"),
               row("E4.5e8", 0.334, 900.0, baseline="liggghts", engine="liggghts"),
               row("dt0.2", 0.341, 210.0), row("fast-E4.5e8", 0.338, 370.0, baseline="dt0.2"),
               row("default", 0.364, 160.0, specimen="base"), row("above-bed", 0.388, 120.0, specimen="base")]
    t = accuracy.trade_effects(summary)
    # a LIGGGHTS run trades the moments' damping: its porosity minus the full law's
    assert t["engine"]["lammps"]["against"] == "liggghts"
    assert t["engine"]["lammps"]["porosity_bulk"]["difference"] == pytest.approx(-0.012)
    # each engine's knob against its own baseline, the default engine's at the fast step
    assert t["stiffness"]["liggghts"]["against"] == "liggghts"
    assert t["stiffness"]["liggghts"]["porosity_bulk"]["difference"] == pytest.approx(-0.003)
    assert t["stiffness"]["liggghts"]["time_ratio"] == pytest.approx(560 / 900)
    assert t["stiffness"]["lammps"]["against"] == "dt0.2"
    assert t["stiffness"]["lammps"]["porosity_bulk"]["difference"] == pytest.approx(0.003)
    # the time step: the fast point makes it, the paper's step undoes it
    assert t["time step"]["lammps"]["point"] == "default" and t["time step"]["lammps"]["against"] == "dt0.2"
    assert t["time step"]["lammps"]["porosity_bulk"]["difference"] == pytest.approx(-0.002)
    # the release, on the mono base specimen: above the bed against the fixed drop
    assert t["release"]["lammps"]["specimen"] == "base"
    assert t["release"]["lammps"]["porosity_bulk"]["difference"] == pytest.approx(0.024)
    assert "gsd.scale" not in t and "liggghts" not in t["time step"]  # not run: no effect claimed
    # a knob turned from the paper's (here fewer size classes) makes the trade; its baseline undoes it
    t = accuracy.trade_effects(summary + [row("dt0.2", 0.326, 300.0, specimen="demo"),
                                          row("K4", 0.331, 240.0, baseline="dt0.2", specimen="demo")])
    k4 = t["size classes"]["lammps"]
    assert (k4["point"], k4["against"], k4["set"], k4["trading_set"]) == ("dt0.2", "K4", "dt0.2", "K4")
    assert k4["porosity_bulk"]["difference"] == pytest.approx(0.005) and k4["time_ratio"] == pytest.approx(0.8)
    # a trade's first specimen with too few seeds gives way to a later one with more, until it has 3
    walls = row("walls", 0.330, 3000.0, baseline="dt0.2", specimen="demo")
    periodic = row("lammps-periodic", 0.362, 150.0, specimen="base")
    t = accuracy.trade_effects(summary + [row("dt0.2", 0.326, 300.0, specimen="demo"), {**walls, "seeds_done": 1},
                                          {**periodic, "seeds_done": 3}])
    assert t["sides"]["lammps"]["specimen"] == "base" and t["sides"]["lammps"]["seeds"] == 2
    (other,) = t["sides"]["lammps"]["also"]  # the demo's one seed is quoted beside it
    assert (other["specimen"], other["seeds"]) == ("demo", 1)
    assert other["porosity_bulk"]["difference"] == pytest.approx(0.326 - 0.330)
    t = accuracy.trade_effects(summary + [row("dt0.2", 0.326, 300.0, specimen="demo"), {**walls, "seeds_done": 3},
                                          {**periodic, "seeds_done": 3}])
    assert t["sides"]["lammps"]["specimen"] == "demo"
    table = accuracy._trades_section(t)
    assert "| release | lammps | base/above-bed | default | 2 | +0.024 (spread 0.001) |" in "\n".join(table)


def test_a_trade_not_measured_names_the_points_that_measure_it():
    study = accuracy.load()
    commands = accuracy.trade_commands(study, {})
    # the first entry: the narrow sand, whose core resolves its walls
    assert commands["sides"]["lammps"] == "python -m sievepack.studies.accuracy --point narrow/dt0.2 --point narrow/periodic"
    assert commands["size classes"]["lammps"].endswith("--point demo/dt0.2 --point demo/K4")
    assert "liggghts" not in commands["sides"]  # no LIGGGHTS point has walls: none to name
    measured = {"sides": {"lammps": {"seeds": 3}}, "release": {"lammps": {"seeds": 2}}}
    commands = accuracy.trade_commands(study, measured)
    assert "lammps" not in commands.get("sides", {}) and "lammps" in commands["release"]  # 3 seeds: nothing to run


def test_a_points_mean_is_resolved_by_students_t_over_its_seeds():
    # 6 seeds of std 0.003: t(0.975, 5) = 2.571, so +- 0.00315; one seed resolves nothing
    assert accuracy.mean_interval(0.003, 6) == pytest.approx(2.5706 * 0.003 / 6 ** 0.5, rel=1e-4)
    assert accuracy.mean_interval(0.003, 1) is None and accuracy.mean_interval(None, 6) is None
    rows = [_row("reference", 1, 0.40), _row("reference", 2, 0.42), _row("default", 1, 0.45)]
    s = {r["point"]: r for r in accuracy.summarise(_study(), rows)}
    # 0.40 and 0.42: s = 0.0141, s / sqrt(2) = 0.01, t(0.975, 1) = 12.706
    assert s["reference"]["porosity_bulk_mean_95"] == pytest.approx(12.706 * 0.01, rel=1e-3)
    assert s["default"]["porosity_bulk_mean_95"] is None


def test_the_seed_scatter_pooled_over_a_specimens_points_is_bartletts_checked():
    from scipy.stats import bartlett
    import numpy as np

    rng = np.random.default_rng(1)
    same = [rng.normal(0.326, 0.003, 6) for _ in range(5)]
    pooled = accuracy.pooled_resolution([(x.std(ddof=1), len(x)) for x in same], 6)
    # Bartlett's statistic from the variances alone is scipy's from the samples
    assert pooled["bartlett_p"] == pytest.approx(bartlett(*same).pvalue, rel=1e-9)
    assert pooled["df"] == 25 and pooled["half_width"] == pytest.approx(2.060 * pooled["std"] / 6 ** 0.5, rel=1e-3)
    # one point ten times as scattered: the test says they differ, and the report keeps each point's own
    differ = same + [rng.normal(0.326, 0.03, 6)]
    assert accuracy.pooled_resolution([(x.std(ddof=1), len(x)) for x in differ], 6)["bartlett_p"] < 0.05
    rows = [{"point": f"p{i}", "porosity_bulk_mean_95": 0.004, "porosity_bulk_n": 6, "porosity_bulk_std": x.std(ddof=1)}
            for i, x in enumerate(differ)]
    assert "they differ, so each point's own half-width stands" in accuracy._resolution(rows, 6)[-1]
    assert "no sign they differ" in accuracy._resolution(rows[:-1], 6)[-1]
    assert accuracy.pooled_resolution([(0.003, 6)], 6) is None  # one point: nothing to pool


def test_a_trades_interval_is_welchs_and_absent_under_two_seeds():
    # equal spreads and seeds: t(0.975, 2 n - 2) sqrt(2 s^2 / n)
    assert accuracy.difference_interval(0.004, 3, 0.004, 3) == pytest.approx(2.776 * (2 * 0.004 ** 2 / 3) ** 0.5, rel=1e-3)
    assert accuracy.difference_interval(0.004, 1, 0.004, 3) is None
    assert accuracy.difference_interval(None, 3, 0.004, 3) is None
    wide = accuracy.difference_interval(0.01, 3, 0.001, 8)
    assert wide > accuracy.difference_interval(0.001, 8, 0.001, 8)


def test_a_run_that_shared_the_machine_is_quoted_by_its_cpu_time():
    # 100 s of wall clock for 40 s of CPU on one rank: it waited 60 s for others
    shared = records.quoted_time({"wall_s": 100.0, "solver_cpu_s": 40.0, "solver_ranks": 1})
    assert shared["wall_s"] == 40.0 and "wall clock read 100 s" in shared["wall_s_note"]
    # two ranks busy all along, an old record with no CPU time, a time already corrected: left alone
    assert records.quoted_time({"wall_s": 100.0, "solver_cpu_s": 195.0, "solver_ranks": 2}) == {}
    assert records.quoted_time({"wall_s": 100.0}) == {}
    assert records.quoted_time({"wall_s": 40.0, "solver_cpu_s": 10.0, "wall_s_note": "CPU time"}) == {}
    row = accuracy._row(_study(), _study()["points"][0], 1, {"stable": True, "wall_s": 100.0, "solver_cpu_s": 40.0})
    assert row["wall_s"] == 40.0 and row["wall_s_note"]


def test_two_studies_writing_one_record_file_keep_each_other_s_records(tmp_path):
    # each holds what it read at its start and what it made since; the later write must not drop the other's
    from sievepack.studies import records
    path = tmp_path / "docs" / "accuracy-runs.json"
    records.write(path, {"demo/a-s1": {"row": 1}})
    first, second = records.read(path), records.read(path)  # two studies start
    first["demo/b-s1"] = {"row": 2}
    records.write(path, first)
    second["demo/c-s1"] = {"row": 3}
    records.write(path, second)  # knows nothing of b
    assert set(records.read(path)) == {"demo/a-s1", "demo/b-s1", "demo/c-s1"}
    second["demo/a-s1"] = {"row": 4}  # a record rewritten (its point rerun) replaces the old one
    records.write(path, second)
    assert records.read(path)["demo/a-s1"] == {"row": 4}
    assert not list(path.parent.glob("*.tmp*"))

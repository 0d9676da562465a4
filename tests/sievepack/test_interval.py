"""The interval study: the committed replicate seeds against the interval each run claims."""

from sievepack.studies import interval as I
from sievepack.studies import records


def test_the_study_file_loads_at_both_scales_and_every_point_is_a_valid_scene():
    for scale in ("full", "quick"):
        study = I.load(I.STUDY, scale)
        assert set(study["specimens"]) == {"base", "graded", "walled", "demo", "wide", "mono_periodic"}
        for name in study["specimens"]:
            I.scene_of(study, name, study["seeds"][0])  # raises on a bad scene
    assert len(I.load(I.STUDY, "full")["seeds"]) >= 8


def test_the_committed_seeds_find_the_interval_honest_where_one_run_claims_it():
    # docs/interval-runs.json holds 8 seeds of each specimen; measured again, the table must still read so
    study = I.load(I.STUDY, "full")
    kept = records.read(I.records_path(study))
    rows = {r["specimen"]: r for r in I.table(study, kept)}
    for name in ("base", "walled"):
        r = rows[name]
        assert r["seeds"] >= 8 and I.BAND[0] <= r["ratio"] <= I.BAND[1], r
    # the periodic Table 2 cell's core is a slab thinner than its largest grain: no run claims an interval
    assert rows["graded"]["seeds"] >= 8 and rows["graded"]["claimed_se"] is None and rows["graded"]["unclaimed"] == 8
    assert rows["graded"]["ratio_before"] < I.BAND[0]  # what the earlier estimator claimed there was too wide
    # the demo's deeper cell: every run claims an interval (its core box is 1.2 d_max thick)
    assert rows["demo"]["seeds"] >= 8 and rows["demo"]["claimed_se"] is not None and not rows["demo"]["unclaimed"]
    # the mono periodic cell: one run's slab interval is no guide (the five seeds claimed 0.05-2x the scatter)
    mono = rows["mono_periodic"]
    assert mono["seeds"] >= 8 and min(mono["run_ratios"]) < 0.1 and not I.BAND[0] <= mono["ratio"] <= I.BAND[1]


def test_the_like_specimens_every_report_reads_are_the_committed_seeds(tmp_path):
    # the table postproc ships is what the interval study's records give today, not a copy that went stale
    import json
    study = I.load(I.STUDY, "full")
    rows = I.table(study, records.read(I.records_path(study)))
    fresh = json.loads(I.write_like_specimens(rows, tmp_path / "like.json").read_text())
    assert fresh == json.loads(I.LIKE_SPECIMENS.read_text())
    kinds = {r["specimen"]: (r["sides"], r["grading"]) for r in fresh["specimens"]}
    assert kinds["mono_periodic"] == ("periodic", "mono") and kinds["walled"] == ("walled", "graded")


def test_an_unknown_specimen_is_refused_in_one_line(capsys):
    assert I.main(["--specimen", "nope", "--report"]) == 2
    err = capsys.readouterr().err
    assert "--specimen nope: no such specimen" in err and len(err.strip().splitlines()) == 1

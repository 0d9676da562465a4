"""The combined report: built from whatever points are finished, missing ones named, every point in the CSV."""
import csv
import json
import shutil

from pathlib import Path

import pytest

from sievepack.studies import paper as P
from sievepack.studies import study as S
from sievepack import runner
from sievepack.scene import REPO


@pytest.mark.solver
@pytest.mark.xdist_group("quick-batch")  # with test_study: one run of the quick study for both
def test_paper_report_from_a_quick_study(quick_batch, tmp_path, monkeypatch):
    shutil.copytree(quick_batch[0], tmp_path / "runs")  # this test removes them, as a fresh clone has none
    _isolate(tmp_path, monkeypatch)
    S.run_study(REPO / "studies" / "batch.toml", scale="quick", jobs=2, progress=False)  # reused: records them
    report = P.build_paper("quick", out=tmp_path / "paper")
    text = report.read_text()
    assert "4 of 4 points complete" in text  # the batch study
    assert "0 of 4 points complete" in text  # the count study, not run here
    assert "## Which reading of the drop height" in text and "| 200 | not run yet | not run yet |" in text
    rows = list(csv.DictReader(open(tmp_path / "paper" / "points.csv")))
    assert {r["study"] for r in rows} == {"study-batch", "study-count", "study-count-bed", "study-height",
                                          "study-height-bed", "study-ratio", "study-ratio-n1000", "study-ratio-n2000",
                                          "study-ratio-n10000", "study-ratio-n20000", "study-gsd"}
    done = [r for r in rows if r["stable"] == "True"]
    assert len(done) == 4 and all(r["study"] == "study-batch" for r in done)
    assert (tmp_path / "paper" / "study-batch-porosity_paper.png").stat().st_size > 5000
    if S.PAPER_RESULTS.exists():  # the paper's 20 % point sits in the comparison table, every quantity beside it
        assert "| study-batch | `porosity_paper` | 20 | 0.443 |" in text
        assert "| study-batch | `porosity_core` | 20 | 0.443 |" in text
        solid = next(line for line in text.splitlines() if line.startswith("| study-batch | `order.solid_fraction_core` | 20 |"))
        assert "| n/a |" in solid and "about 1 %" in solid  # the paper prints no order value; the row says so

    # A fresh clone has the records in git and no run directories: the report is the same, and no solver runs.
    kept = json.loads(S.records_path({"name": "study-batch"}).read_text())
    assert sorted(kept) == ["2-s1", "2-s2", "20-s1", "20-s2"]
    assert all(str(tmp_path) not in json.dumps(r) for r in kept.values())  # no machine's path in git
    shutil.rmtree(tmp_path / "runs")
    monkeypatch.setattr(runner, "run_scene", _no_solver)
    again = P.build_paper("quick", out=tmp_path / "paper-again").read_text()
    assert "4 of 4 points complete" in again
    table = lambda t: [ln for ln in t.splitlines() if ln.startswith("| study-batch | `porosity_paper`")]  # noqa: E731
    assert table(again) == table(text)
    # and a study run again reuses its records rather than the solver
    assert len(S.run_study(REPO / "studies" / "batch.toml", scale="quick", jobs=1, progress=False)["rows"]) == 4
    # a record whose deck no longer matches what the scene renders is not used
    stale = {k: {**r, "deck_sha256": "0" * 64} for k, r in kept.items()}
    S.records_path({"name": "study-batch"}).write_text(json.dumps(stale))
    assert S.point_result(S.load_study(REPO / "studies" / "batch.toml", "quick"), 2, 1) is None


def _no_solver(*args, **kwargs):
    raise AssertionError("a solver was started")


def _isolate(tmp_path, monkeypatch):
    """Runs in tmp_path, not in the working tree's runs/ (records: conftest.study_records_in_tmp)."""
    monkeypatch.setattr(S, "study_dir", lambda st: tmp_path / "runs" / st["name"])
    monkeypatch.setattr(P, "study_dir", lambda st: tmp_path / "runs" / st["name"])


def test_paper_report_with_nothing_run_says_so(tmp_path, monkeypatch):
    from sievepack.errors import SievepackError

    _isolate(tmp_path, monkeypatch)
    with pytest.raises(SievepackError, match="no study has a finished point yet"):
        P.build_paper("quick", out=tmp_path / "paper")


def test_a_trend_whose_quantity_the_points_lack_says_why_not_that_nothing_ran():
    # N 1000 of the ratio study: every point stable, but a bed 1.8 d_max deep has no core box
    study = {"name": "study-ratio-n1000", "key": "gsd.mix_radii", "values": [[0.8, 1.0], [0.5, 1.0]], "x": [0.8, 0.5],
             "log_x": False, "trends": {"porosity_core": {"paper": "porosity_vs_size_ratio", "direction": "rises"}},
             "peaks": {}}
    rows = [{"value": S.value_label(v), "seed": s, "stable": True, "porosity_core": None,
             "porosity_core_note": "bed too thin for a measurement box"} for v in study["values"] for s in (1, 2)]
    (row,) = P._trend_rows(study, rows)
    assert row[-1] == "not applicable" and "no value at the 4 stable points (bed too thin" in row[4]
    assert P._trend_rows(study, [])[0][-1] == "not measured"


def test_the_ratio_studies_are_judged_across_n_as_the_paper_states_them():
    # Fig. 5's "the changed rate ... decreased" as N reaches 10000: seeds whose porosity falls 0.02 from
    # N 5000 to 10000 and 0.001 after must read as a slowing; a quantity no seed has reads n/a, not a value
    level = {5000: 0.40, 10000: 0.38, 20000: 0.379}
    swept = {}
    for name, n in (("ratio", 5000), ("ratio-n10000", 10000), ("ratio-n20000", 20000)):
        study = S.load_study(REPO / "studies" / f"{name}.toml", "full")
        rows = [{"value": S.value_label(v), "seed": s, "stable": True, "porosity_core": level[n] + 0.01 * x + 0.0005 * s,
                 "porosity_paper_landed": None, "fabric_core.anisotropy_horizontal": 0.01 / (n / 5000),
                 "fabric.anisotropy_horizontal": 0.02} for v, x in zip(study["values"], study["x"]) for s in (1, 2, 3)]
        swept[study["name"]] = (study, rows)
    drawn = {}
    text = "\n".join(P._ratio_across_n(swept, lambda data: drawn.update(data) or Path("across.png")))
    assert "](across.png)" in text
    # the figure gets the table's numbers: per metric and ratio, (N, mean, seed std) where a value exists
    assert drawn["porosity_paper_landed"][0.8] == []
    (n, mean, std), = [p for p in drawn["porosity_core"][0.5] if p[0] == 20000]
    assert mean == pytest.approx(0.385) and std == pytest.approx(0.0005)
    assert "| 20000 | 0.5 | n/a | 0.385 +- 0.0005 (3) | 0.0025 +- 0 (3) | 0.02 +- 0 (3) |" in text
    assert "| `porosity_core` | 0.8 | -0.0200 | -0.0010 | +0.0190 +- " in text
    slowing = [ln for ln in text.splitlines() if ln.startswith("| `porosity_core` | ") and "-0.0200" in ln]
    assert len(slowing) == 3 and all(ln.endswith("| reproduced |") for ln in slowing)
    assert "| `porosity_paper_landed` | 0.8 | n/a | n/a | n/a: needs seeds at all three values" in text
    assert "| `fabric_core.anisotropy_horizontal` | 0.5 | 5000, 10000, 20000 | -0.0125 +- 0.0021 | reproduced |" in text
    # the quick scale runs every ratio study at the same N: no sweep over N to judge, and it says so
    quick = {n: (S.load_study(REPO / "studies" / f"{f}.toml", "quick"), []) for n, f in
             (("study-ratio", "ratio"), ("study-ratio-n10000", "ratio-n10000"))}
    assert "no sweep over N to judge" in "\n".join(P._ratio_across_n(quick))

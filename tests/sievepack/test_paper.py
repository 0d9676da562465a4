"""The combined report: built from whatever points are finished, missing ones named, every point in the CSV."""
import csv

import pytest

from sievepack.studies import paper as P
from sievepack.studies import study as S
from sievepack.scene import REPO


@pytest.mark.solver
def test_paper_report_from_a_quick_study(tmp_path, monkeypatch):
    monkeypatch.setattr(S, "study_dir", lambda st: tmp_path / "runs" / st["name"])
    monkeypatch.setattr(P, "study_dir", lambda st: tmp_path / "runs" / st["name"])
    S.run_study(REPO / "studies" / "batch.toml", scale="quick", jobs=2, progress=False)
    report = P.build_paper("quick", out=tmp_path / "paper")
    text = report.read_text()
    assert "4 of 4 points complete" in text  # the batch study
    assert "0 of 4 points complete" in text  # the count study, not run here
    rows = list(csv.DictReader(open(tmp_path / "paper" / "points.csv")))
    assert {r["study"] for r in rows} == {"study-batch", "study-count", "study-height", "study-ratio", "study-gsd"}
    done = [r for r in rows if r["stable"] == "True"]
    assert len(done) == 4 and all(r["study"] == "study-batch" for r in done)
    assert (tmp_path / "paper" / "study-batch-porosity_paper.png").stat().st_size > 5000
    if S.PAPER_RESULTS.exists():  # the paper's 20 % point sits in the comparison table, every quantity beside it
        assert "| study-batch | `porosity_paper` | 20 | 0.443 |" in text
        assert "| study-batch | `porosity_core` | 20 | 0.443 |" in text
        solid = next(line for line in text.splitlines() if line.startswith("| study-batch | `order.solid_fraction_core` | 20 |"))
        assert "| n/a |" in solid and "about 1 %" in solid  # the paper prints no order value; the row says so


def test_paper_report_with_nothing_run_says_so(tmp_path, monkeypatch):
    from sievepack.errors import SievepackError

    monkeypatch.setattr(S, "study_dir", lambda st: tmp_path / "runs" / st["name"])
    monkeypatch.setattr(P, "study_dir", lambda st: tmp_path / "runs" / st["name"])
    with pytest.raises(SievepackError, match="no study has a finished point yet"):
        P.build_paper("quick", out=tmp_path / "paper")

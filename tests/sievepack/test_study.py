"""Studies end to end at quick scale: points run, reruns reuse them, the report sets ours beside the paper."""
import csv
import json

import pytest

from sievepack.errors import SievepackError
from sievepack.scene import REPO
from sievepack import study as S


@pytest.mark.solver
def test_quick_batch_study_end_to_end(tmp_path, monkeypatch):
    monkeypatch.setattr(S, "study_dir", lambda st: tmp_path / st["name"])
    result = S.run_study(REPO / "studies" / "batch.toml", scale="quick", jobs=2, progress=False)
    out = tmp_path / "study-batch"
    rows = list(csv.DictReader(open(out / "summary.csv")))
    assert len(rows) == 4 and all(r["stable"] == "True" for r in rows)
    assert {r["value"] for r in rows} == {"2", "20"}
    report = (out / "report.md").read_text()
    assert "porosity_paper" in report and "| 20 |" in report
    summary = {r["value"]: r for r in result["summary"]}
    if S.PAPER_RESULTS.exists():
        assert summary[20]["porosity_paper_paper"] == 0.443  # the paper's 20 % point
    # A rerun reuses every finished point: no solver run, same numbers.
    before = json.loads((out / "2-s1" / "metrics.json").read_text())["wall_s"]
    again = S.run_study(REPO / "studies" / "batch.toml", scale="quick", jobs=1, progress=False)
    assert json.loads((out / "2-s1" / "metrics.json").read_text())["wall_s"] == before
    assert [r["porosity_paper"] for r in again["rows"]] == [r["porosity_paper"] for r in result["rows"]]


def test_study_file_errors(tmp_path):
    bad = tmp_path / "s.toml"
    bad.write_text('[study]\nname = "x"\nkey = "insertion.batch_percent"\n')
    with pytest.raises(SievepackError, match=r"study\.values is required"):
        S.load_study(bad)
    bad.write_text('[study]\nname = "x"\nkey = "insertion.batch_pct"\nvalues = [1]\n')
    with pytest.raises(SievepackError, match=r"unknown key insertion\.batch_pct"):
        S.load_study(bad)


@pytest.mark.parametrize("name", ["batch", "count", "height", "ratio"])
def test_shipped_studies_validate_at_both_scales(name):
    for scale in ("full", "quick"):
        st = S.load_study(REPO / "studies" / f"{name}.toml", scale)
        assert st["values"] and st["seeds"]
    assert len(S.load_study(REPO / "studies" / f"{name}.toml", "full")["seeds"]) >= 3

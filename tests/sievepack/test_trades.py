"""docs/accuracy-trades.json as a run's report reads it."""
import json

from sievepack import trades


def test_the_committed_trades_are_read_and_a_file_of_another_layout_is_not(tmp_path, monkeypatch):
    data = trades.measured_trades()
    assert data is not None and "time step" in data["trades"]  # the file in git, as the accuracy study wrote it
    assert all(e["engine"] == engine for by_engine in data["trades"].values() for engine, e in by_engine.items())
    # the layout before 2026-12-21 (one effect per trade): no trades, rather than a report that fails the run
    old = tmp_path / "accuracy-trades.json"
    old.write_text(json.dumps({"trades": {"gsd.scale": {"point": "scale5", "seeds": 2, "engine": "liggghts"}}}))
    monkeypatch.setattr(trades, "TRADES", old)
    assert trades.measured_trades() is None
    old.write_text("{not json")
    assert trades.measured_trades() is None

"""What the demo's trades measured in the accuracy study: docs/accuracy-trades.json, as the run report reads it.

sievepack/studies/accuracy.py writes the file from the graded specimen's points (the scale, the stiffness,
the sides, each against the default); a run's report quotes it under "What this scene trades".
"""
from __future__ import annotations

import json

from sievepack.scene import REPO

TRADES = REPO / "docs" / "accuracy-trades.json"
# what the consolidation study measured of the loading's choices (sievepack/studies/consolidation.py)
CONSOLIDATION_TRADES = REPO / "docs" / "consolidation-trades.json"


def measured_trades() -> dict | None:
    """The measured trades, or None when the accuracy study has not written them, or wrote them unreadably
    or in another layout than this version's (each trade: its effect per engine). A report then says the
    trades are not measured; a run is never lost to its report."""
    try:
        data = json.loads(TRADES.read_text())
    except (OSError, ValueError):
        return None
    try:
        consolidation = json.loads(CONSOLIDATION_TRADES.read_text())
    except (OSError, ValueError):
        consolidation = None
    trades = data.get("trades") if isinstance(data, dict) else None
    if not isinstance(trades, dict) or not all(
            isinstance(by_engine, dict) and all(isinstance(e, dict) and "point" in e and "seeds" in e
                                                for e in by_engine.values())
            for by_engine in trades.values()):
        return None
    if isinstance(consolidation, dict):
        data = {**data, "consolidation": consolidation}
    return data

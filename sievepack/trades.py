"""What the demo's trades measured in the accuracy study: docs/accuracy-trades.json, as the run report reads it.

sievepack/studies/accuracy.py writes the file from the graded specimen's points (the scale, the stiffness,
the sides, each against the default); a run's report quotes it under "What this scene trades".
"""
from __future__ import annotations

import json

from sievepack.scene import REPO

TRADES = REPO / "docs" / "accuracy-trades.json"


def measured_trades() -> dict | None:
    """The measured trades, or None when the accuracy study has not written them (or wrote them unreadably)."""
    try:
        return json.loads(TRADES.read_text())
    except (OSError, ValueError):
        return None

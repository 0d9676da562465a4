"""Our gsd package, not PyPI's `gsd` (a trajectory format), must be the one imported."""
from pathlib import Path

import gsd

REPO = Path(__file__).resolve().parents[2]


def test_gsd_is_sievepacks_own_package():
    assert Path(gsd.__file__).resolve().parent == REPO / "gsd"
    assert hasattr(gsd, "load_table") and hasattr(gsd, "discretise")

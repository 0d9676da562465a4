import shutil
from pathlib import Path

import pytest

REPO = Path(__file__).resolve().parent.parent
TABLE2 = REPO / "data" / "table2.csv"


@pytest.fixture
def table2_path() -> Path:
    return TABLE2


@pytest.fixture
def write_csv(tmp_path):
    """Write a CSV from text and return its path."""
    def _write(text: str, name: str = "sieve.csv") -> Path:
        p = tmp_path / name
        p.write_text(text)
        return p
    return _write


def pytest_collection_modifyitems(config, items):
    if shutil.which("liggghts"):
        return
    skip = pytest.mark.skip(reason="liggghts is not installed (run `make test`, which installs it)")
    for item in items:
        if "solver" in item.keywords:
            item.add_marker(skip)

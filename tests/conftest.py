import os
import shutil
from pathlib import Path

import pytest
from hypothesis import settings

# The property tests draw the same examples on every run: a CI that goes red must be red for a change,
# not for a draw (a random draw once failed a filtering health check). HYPOTHESIS_PROFILE=explore
# draws new ones.
settings.register_profile("ci", derandomize=True, database=None)
settings.register_profile("explore")
settings.load_profile(os.environ.get("HYPOTHESIS_PROFILE", "ci"))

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
    # The solver's tests first: xdist hands tests out in this order, so the long ones start early and the
    # quick pure ones fill in whichever worker frees up, and no worker sits idle while the other finishes
    # a long run at the end (sorted stably: within each kind the files' order is kept)
    items.sort(key=lambda item: 0 if ("solver" in item.keywords or "cluster" in item.keywords) else 1)
    if shutil.which("liggghts"):
        return
    skip = pytest.mark.skip(reason="liggghts is not installed (run `make test`, which installs it)")
    for item in items:
        if "solver" in item.keywords:
            item.add_marker(skip)


SMALL_SCENE = REPO / "scenes" / "small.toml"


@pytest.fixture(scope="session")
def small_run(tmp_path_factory):
    """The CI-sized scene run once by the real solver; tests read its outputs, never write them."""
    if not shutil.which("liggghts"):
        pytest.skip("liggghts is not installed")
    from sievepack.runner import run_scene

    out = tmp_path_factory.mktemp("runs") / "small"
    result = run_scene(SMALL_SCENE, [], out=out, progress=False)
    return out, result


@pytest.fixture(scope="session")
def small_run_liggghts(tmp_path_factory):
    """The same scene on LIGGGHTS, which is not the default engine but stays first-class."""
    if not shutil.which("liggghts"):
        pytest.skip("liggghts is not installed")
    from sievepack.runner import run_scene

    out = tmp_path_factory.mktemp("runs") / "small-liggghts"
    result = run_scene(SMALL_SCENE, ["engine.name=liggghts"], out=out, progress=False)
    return out, result


@pytest.fixture(autouse=True)
def study_records_in_tmp(tmp_path_factory, monkeypatch):
    """Study records go to a directory of the test's own: the working tree's docs/ hold the real ones,
    and one test's points must not stand for another's."""
    from sievepack.studies import study

    where = tmp_path_factory.mktemp("records")
    monkeypatch.setattr(study, "records_path", lambda st: where / f"{st['name']}.json")
    return where


@pytest.fixture(scope="session")
def quick_batch(tmp_path_factory):
    """The quick batch study run once by the real solver (runs and records in a directory of its own);
    tests that change what is there work on a copy. Returns (runs directory, the study's result)."""
    if not shutil.which("liggghts"):
        pytest.skip("liggghts is not installed")
    from sievepack.studies import study

    home = tmp_path_factory.mktemp("quick-batch")
    with pytest.MonkeyPatch.context() as mp:
        mp.setattr(study, "study_dir", lambda st: home / "runs" / st["name"])
        mp.setattr(study, "records_path", lambda st: home / "records" / f"{st['name']}.json")
        result = study.run_study(REPO / "studies" / "batch.toml", scale="quick", jobs=2, progress=False)
    return home / "runs", result

import os
import re
import shlex
import shutil
import subprocess
import sys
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


# The longest tests, by function, as `pytest --durations` measured them (s, 2026-12-21, 2 workers): started
# first, so that no worker is left running one of them alone at the end (longest first packs two workers best).
LONGEST = {"test_limits_with_rolling_resistance_and_matched_to_the_laboratory": 69,
           "test_wide_gradings_keep_every_sphere_over_five_seeds": 59,
           "test_a_targeted_run_meets_its_void_ratio_and_an_unreachable_one_is_refused_at_once": 49,
           "test_same_scene_same_specimen_in_both_engines": 44,
           "test_a_task_with_fewer_ranks_or_serial_copies_fails_loudly": 38,
           "test_the_limits_bracket_a_deposit_of_the_soil_and_later_runs_read_them": 32,
           "test_a_readme_command_runs": 28, "test_paper_report_from_a_quick_study": 25,
           "test_with_the_friction_fixed_the_arrival_alone_reaches_the_target": 23,
           "test_one_run_on_slurm_is_analysed_as_a_local_run": 21,
           "test_a_study_on_slurm_runs_each_point_on_the_ranks_asked_and_matches_a_local_run": 17}


def pytest_collection_modifyitems(config, items):
    # The solver's tests first, the longest of them before the rest: xdist hands tests out in this order,
    # so the long ones start early and the quick pure ones fill in whichever worker frees up, and no worker
    # sits idle while the other finishes a long run at the end (sorted stably: otherwise the files' order)
    def key(item):
        slow = "solver" in item.keywords or "cluster" in item.keywords
        return (0 if slow else 1, -LONGEST.get(getattr(item, "originalname", item.name), 0))

    items.sort(key=key)
    if shutil.which("liggghts"):
        return
    skip = pytest.mark.skip(reason="liggghts is not installed (run `make test`, which installs it)")
    for item in items:
        if "solver" in item.keywords:
            item.add_marker(skip)


SMALL_SCENE = REPO / "scenes" / "small.toml"


def two_size_cell(name: str, count: int, extra: str = "") -> str:
    """A scene (TOML text) of a small periodic cell of two sizes (r 6 and 10 mm, half by number, so it does not
    crystallise), released on the bed: a bed deep enough for a core box that deposits in a few seconds."""
    return (f'[scene]\nname = "{name}"\n[box]\nwidth = 0.12\ndepth = 0.12\nsides = "periodic"\n'
            '[gsd]\nmix_radii = [0.006, 0.01]\nmix_number_fractions = [0.5, 0.5]\n'
            f'[particles]\ncount = {count}\n[material]\nyoungs_modulus = 1e8\n[time]\ndt_fraction = 0.2\n'
            '[insertion]\nvolume_fraction = 0.2\nrelease = "above_bed"\ngap = 0.0\n' + extra)

# A README run at the suite's size, in a directory of the test's: 600 spheres on one rank (the README's
# --np 2 is for its 7000 spheres; --np 1 comes last, so it wins). At 600 the sand's bed is two grains
# deep and coarse grains throw fines above the tallest bed the domain holds, so the same run is the
# hard case of a batch that waits (tests/sievepack/test_hard_cases.py).
QUICK_RUN = ["--set", "particles.count=600", "--quiet", "--np", "1"]


def readme_commands():
    """Every command line of the README's sh blocks."""
    for block in re.findall(r"^```sh\n(.*?)^```", (REPO / "README.md").read_text(), re.S | re.M):
        yield from (line for line in block.splitlines() if line.strip())


def run_readme_command(line: str, out: Path) -> subprocess.CompletedProcess:
    argv = shlex.split(line, comments=True)
    if argv[1] == "run":
        argv += QUICK_RUN + ["--out", str(out)]
    env = dict(os.environ, PATH=f"{Path(sys.executable).parent}{os.pathsep}{os.environ.get('PATH', '')}")
    return subprocess.run(argv, cwd=REPO, env=env, capture_output=True, text=True, timeout=300)


@pytest.fixture(scope="session")
def readme_run(tmp_path_factory):
    """The README's `sievepack run` line at QUICK_RUN, run once for the tests that read it (both are in
    the xdist group "readme-run", so one worker runs it)."""
    if not shutil.which("liggghts"):
        pytest.skip("liggghts is not installed")
    (line,) = [c for c in readme_commands() if c.split()[:2] == ["sievepack", "run"] and "# long:" not in c]
    out = tmp_path_factory.mktemp("readme") / "run"
    return out, run_readme_command(line, out)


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
        result = study.run_study(REPO / "studies" / "batch.toml", scale="quick", jobs=2, progress=False,
                                  plots=False)
    return home / "runs", result

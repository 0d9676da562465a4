"""The README and the manual in docs/: links that resolve, commands that run, a key page that cannot drift."""
import os
import re
import shlex
import subprocess
import sys
from pathlib import Path

import pytest

from conftest import REPO
from sievepack import scene_keys

PAGES = [REPO / "README.md"] + sorted((REPO / "docs").rglob("*.md"))
LINK = re.compile(r"!?\[[^\]]*\]\(([^)\s]+)\)")
README = (REPO / "README.md").read_text()
README_LINES_MAX = 250
# a README command at quick scale: a run gets a bed that deposits in seconds, in a directory of the test's
# A 1000-sphere cell, on one rank: the README's --np 2 is for its 7000 spheres; at 1000 two ranks
# took 52 s of both cores beside the suite's other worker, one rank 27 s of one (--np 1 comes last, so it wins).
QUICK_RUN = ["--set", "particles.count=1000", "--quiet", "--np", "1"]


def _blocks(lang: str) -> list[str]:
    return re.findall(rf"^```{lang}\n(.*?)^```", README, re.S | re.M)


def test_every_relative_link_resolves():
    broken = []
    for page in PAGES:
        for target in LINK.findall(page.read_text()):
            if re.match(r"[a-z]+:", target) or target.startswith("#"):
                continue
            if not (page.parent / target.split("#")[0]).exists():
                broken.append(f"{page.relative_to(REPO)}: {target}")
    assert not broken


def test_the_readme_is_a_page_and_points_into_the_manual():
    assert len(README.splitlines()) <= README_LINES_MAX
    assert "make test" in README
    linked = {t for t in LINK.findall(README) if t.startswith("docs/")}
    index = (REPO / "docs" / "index.md").read_text()
    for page in (REPO / "docs").glob("*.md"):  # every manual page is reachable from the index
        assert page.name == "index.md" or f"({page.name})" in index, page.name
    assert "docs/index.md" in linked


def test_the_scene_key_page_is_the_schemas():
    assert (REPO / "docs" / "scene-keys.md").read_text() == scene_keys.markdown(), \
        "docs/scene-keys.md is stale: python -m sievepack.scene_keys"


def test_the_readmes_scene_is_the_shipped_one():
    shipped = (REPO / "scenes" / "my-sand.toml").read_text()
    (block,) = _blocks("toml")
    assert block in shipped


def _commands():
    for block in _blocks("sh"):
        for line in block.splitlines():
            if line.strip():
                yield line


def test_every_readme_command_is_run_here_or_marked_long_with_its_time():
    for line in _commands():
        if line.split()[0] == "make":
            assert re.search(r"# long: .*measured", line), f"{line!r}: mark a make target long, with its measured time"


@pytest.mark.solver
@pytest.mark.parametrize("line", [c for c in _commands() if not re.search(r"# long:", c)])
def test_a_readme_command_runs(line, tmp_path):
    argv = shlex.split(line, comments=True)
    assert argv[0] == "sievepack", f"{line!r}: only sievepack commands are run here"
    if argv[1] == "run":
        argv += QUICK_RUN + ["--out", str(tmp_path / "run")]
    env = dict(os.environ, PATH=f"{Path(sys.executable).parent}{os.pathsep}{os.environ.get('PATH', '')}")
    proc = subprocess.run(argv, cwd=REPO, env=env, capture_output=True, text=True, timeout=300)
    assert proc.returncode == 0, proc.stderr[-2000:]
    if argv[1] == "run":
        assert (tmp_path / "run" / "report.md").exists() and (tmp_path / "run" / "specimen.data").exists()

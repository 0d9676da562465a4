"""The README and the manual in docs/: links that resolve, commands that run, a key page that cannot drift."""
import re

import pytest

from conftest import REPO, readme_commands, run_readme_command
from sievepack import scene_keys

PAGES = [REPO / "README.md"] + sorted((REPO / "docs").rglob("*.md"))
LINK = re.compile(r"!?\[[^\]]*\]\(([^)\s]+)\)")
README = (REPO / "README.md").read_text()
README_LINES_MAX = 250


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


def test_every_readme_command_is_run_here_or_marked_long_with_its_time():
    for line in readme_commands():
        if line.split()[0] == "make":
            assert re.search(r"# long: .*measured", line), f"{line!r}: mark a make target long, with its measured time"


@pytest.mark.solver
@pytest.mark.xdist_group("readme-run")
@pytest.mark.parametrize("line", [c for c in readme_commands() if not re.search(r"# long:", c)])
def test_a_readme_command_runs(line, tmp_path, request):
    assert line.split()[0] == "sievepack", f"{line!r}: only sievepack commands are run here"
    if line.split()[1] == "run":  # run once for this test and the hard case that reads it (conftest.readme_run)
        out, proc = request.getfixturevalue("readme_run")
    else:
        out, proc = tmp_path / "run", run_readme_command(line, tmp_path / "run")
    assert proc.returncode == 0, proc.stderr[-2000:]
    if line.split()[1] == "run":
        assert (out / "report.md").exists() and (out / "specimen.data").exists()

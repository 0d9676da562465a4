"""The built wheel, installed into a fresh venv, runs a ready scene from a directory of the user's: the templates,
presets, ready scenes and their sieve tables ship in it, and the run lands in that directory."""
import json
import os
import shutil
import subprocess
import sys
import sysconfig
import zipfile

import pytest

from sievepack.scene import REPO


@pytest.mark.solver
def test_the_wheel_runs_a_ready_scene_from_another_directory(tmp_path):
    # built from a copy of the sources, so the build's own files (build/, *.egg-info) stay out of the repository
    src = tmp_path / "src"
    src.mkdir()
    for part in ("pyproject.toml", "sievepack", "gsd", "postproc", "templates", "scenes", "data"):
        copy = shutil.copytree if (REPO / part).is_dir() else shutil.copy
        copy(REPO / part, src / part, **({"ignore": shutil.ignore_patterns("__pycache__")} if copy is shutil.copytree
                                         else {}))
    wheels = tmp_path / "wheels"
    subprocess.run([sys.executable, "-m", "pip", "wheel", "--quiet", "--no-deps", "--no-build-isolation", "-w",
                    str(wheels), str(src)], check=True, capture_output=True, text=True)
    wheel = next(wheels.glob("sievepack-*.whl"))
    names = zipfile.ZipFile(wheel).namelist()
    for shipped in ("sievepack/templates/lammps/deposit.lmp.j2", "sievepack/templates/common/base.lmp.j2",
                    "sievepack/presets.toml", "sievepack/scenes/table2-demo.toml", "sievepack/data/table2.csv"):
        assert shipped in names
    fresh = tmp_path / "fresh"
    subprocess.run([sys.executable, "-m", "venv", str(fresh)], check=True)
    py = fresh / "bin" / "python"
    subprocess.run([str(py), "-m", "pip", "install", "--quiet", "--no-deps", "--no-index", str(wheel)], check=True,
                   capture_output=True, text=True)
    # its dependencies from this venv (the registry may be out of reach): a path, not this venv's .pth files, so
    # the editable install of the repository stays out of sight
    site = subprocess.run([str(py), "-c", "import sysconfig; print(sysconfig.get_paths()['purelib'])"],
                          check=True, capture_output=True, text=True).stdout.strip()
    (fresh / site.split(str(fresh) + "/", 1)[1]).joinpath("deps.pth").write_text(sysconfig.get_paths()["purelib"] + "\n")
    work = tmp_path / "mine"
    work.mkdir()
    env = {**os.environ, "PATH": f"{fresh / 'bin'}:{sys.prefix}/bin:{os.environ.get('PATH', '')}"}
    env.pop("SIEVEPACK_WORK", None)
    where = subprocess.run([str(py), "-c", "import sievepack; print(sievepack.__file__)"], cwd=work, env=env,
                           check=True, capture_output=True, text=True).stdout
    assert where.startswith(str(fresh))
    assert subprocess.run([str(fresh / "bin" / "sievepack"), "--version"], env=env, capture_output=True,
                          text=True).stdout.strip() == "sievepack 0.1.0"
    run = subprocess.run([str(fresh / "bin" / "sievepack"), "run", "small", "--quiet", "--no-plots"], cwd=work, env=env,
                         capture_output=True, text=True)
    assert run.returncode == 0, run.stderr[-1000:]
    m = json.loads((work / "runs" / "small" / "metrics.json").read_text())
    assert m["stable"] and m["n_particles"] == 300
    assert run.stdout.strip().splitlines()[-1] == f"report: {work / 'runs' / 'small' / 'report.md'}"

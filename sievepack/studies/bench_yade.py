"""sievepack against the paper's own code, YADE, in one run on one machine (docs/bench.md, Against the paper's code).

The base protocol at N = YADE_N: YADE (Debian's `yade`, installed here when missing, never by `make setup`) runs
studies/yade/base_protocol.py on one thread; then `sievepack run --np 1` of the same scene. Both times are the
solver's own (YADE's O.run, LAMMPS' loop), compared per step since each run stops on its own step. Both
specimens are measured by the same analysis."""
from __future__ import annotations

import json
import os
import shutil
import subprocess
import time
from pathlib import Path

from postproc.analyze import analyze_spheres
from sievepack.runner import run_scene
from sievepack.scene import REPO

SCRIPT = REPO / "studies" / "yade" / "base_protocol.py"
YADE_N = 2000
SEED = 1


def ensure_yade() -> str:
    """The yade command, installing Debian's package first where it is missing (the bench only)."""
    found = shutil.which("yade")
    if found:
        return found
    sudo = [] if os.geteuid() == 0 else ["sudo"]
    env = {**os.environ, "DEBIAN_FRONTEND": "noninteractive"}
    subprocess.run(sudo + ["apt-get", "install", "-y", "-qq", "--no-install-recommends", "yade"], check=True, env=env,
                   stdout=subprocess.DEVNULL)
    found = shutil.which("yade")
    if not found:
        raise RuntimeError("bench: apt-get installed yade but no `yade` command is on PATH")
    return found


def run_yade(tmp: Path, n: int = YADE_N, seed: int = SEED) -> dict:
    yade = ensure_yade()
    out = tmp / "yade.json"
    env = {**os.environ, "SP_N": str(n), "SP_SEED": str(seed), "SP_OUT": str(out), "OMP_NUM_THREADS": "1"}
    t0 = time.perf_counter()
    proc = subprocess.run([yade, "-j", "1", "-n", "-x", str(SCRIPT)], cwd=tmp, env=env, capture_output=True, text=True)
    whole = time.perf_counter() - t0
    if proc.returncode != 0 or not out.exists():
        raise RuntimeError(f"bench: yade failed: {proc.stdout[-500:]} {proc.stderr[-500:]}")
    got = json.loads(out.read_text())
    version = subprocess.run(["dpkg-query", "-W", "-f", "${Version}", "yade"], capture_output=True, text=True).stdout
    csv = tmp / "yade-spheres.csv"
    csv.write_text("x,y,z,r\n" + "".join(f"{x!r},{y!r},{z!r},{r!r}\n" for x, y, z, r in got.pop("spheres")))
    m = analyze_spheres(csv, box=(0.0, 1.0, 0.0, 0.3, 0.0), json_out=tmp / "yade.metrics.json", plots=False)
    return {**got, "whole_s": whole, "version": version, "porosity_bulk": m.get("porosity_bulk"),
            "coordination": (m.get("coordination_geometric") or m.get("coordination") or {}).get("coordination_mean")}


def run_ours(tmp: Path, n: int = YADE_N, seed: int = SEED) -> dict:
    out = tmp / "sievepack"
    t0 = time.perf_counter()
    res = run_scene(None, [f"particles.count={n}", f"insertion.seed={seed}"], out=out, np_ranks=1, progress=False,
                    plots=False)
    whole = time.perf_counter() - t0
    m = json.loads((out / "metrics.json").read_text())
    loop = sum(p["wall_s"] for p in m["phases"].values())
    dt = json.loads((out / "plan.json").read_text())["dt"]
    return {"steps": res["steps"], "wall_s": loop, "solver_s": res["wall_s"], "whole_s": whole, "dt": dt,
            "porosity_bulk": m.get("porosity_bulk"),
            "coordination": (m.get("coordination_geometric") or {}).get("coordination_mean")}


def against_yade(tmp: Path) -> dict:
    """YADE, then sievepack, one after the other (module comment)."""
    (tmp / "y").mkdir()
    y = run_yade(tmp / "y")
    o = run_ours(tmp)
    return {"n": YADE_N, "seed": SEED, "yade": y, "ours": o,
            "per_step_ratio": (o["wall_s"] / o["steps"]) / (y["wall_s"] / y["steps"])}

"""`make bench`: the paper's base case in both engines on 1 and 2 MPI ranks, and the post-processing at 10^6 spheres.

Prints one table and writes it to docs/bench.md. Numbers are measurements on this machine
in one run (compare ratios, not absolute times, across machines).
"""
from __future__ import annotations

import os
import platform
import tempfile
import time
from pathlib import Path

import numpy as np

from sievepack.scene import REPO


def _solver_rows(np_list=(1, 2), engines=("liggghts", "lammps")) -> list[dict]:
    from sievepack.runner import run_scene

    rows = []
    for engine in engines:
        for np_ranks in np_list:
            with tempfile.TemporaryDirectory() as tmp:
                t0 = time.perf_counter()
                res = run_scene(None, [f"engine.name={engine}"], out=Path(tmp) / "base", np_ranks=np_ranks,
                                progress=False, analyze=False)
                total = time.perf_counter() - t0
            rows.append(_solver_row(engine, np_ranks, res, total))
    return rows


def _solver_row(engine: str, np_ranks: int, res: dict, total: float) -> dict:
    return {"what": f"base case, {engine}, N {res['n_particles']}, {np_ranks} rank(s)", "wall_s": total,
            "solver_s": res["wall_s"], "steps": res["steps"], "stable": res["stable"],
            "particle_steps_per_s": res["particle_steps_per_s"], "overhead_pct": 100.0 * (total - res["wall_s"]) / total}


def _postproc_rows(n=1_000_000) -> list[dict]:
    from gsd.sample import sample_diameters
    from gsd.table import load_table
    from postproc.analyze import specimen_metrics
    from postproc.dumps import read_dump

    rows = []
    table = load_table(REPO / "data" / "table2.csv")
    t0 = time.perf_counter()
    sample_diameters(table, n, 1)
    rows.append({"what": f"sample {n} radii (Eq. 11)", "wall_s": time.perf_counter() - t0})
    # A random loose packing stand-in: jittered simple-cubic lattice, so every metric has work to do.
    side = int(round(n ** (1 / 3)))
    g = (np.arange(side) + 0.5) * 1.0
    x, y, z = (a.ravel() for a in np.meshgrid(g, g, g, indexing="ij"))
    rng = np.random.default_rng(0)
    pos = np.column_stack([x, y, z]) + rng.normal(0, 0.02, (len(x), 3))
    r = np.full(len(x), 0.5)
    with tempfile.TemporaryDirectory() as tmp:
        path = Path(tmp) / "big.dump"
        with open(path, "w") as fh:
            fh.write(f"ITEM: TIMESTEP\n0\nITEM: NUMBER OF ATOMS\n{len(x)}\nITEM: BOX BOUNDS ff ff ff\n"
                     f"0 {side}\n0 {side}\n0 {side}\nITEM: ATOMS id type x y z radius vx vy vz fx fy fz\n")
            data = np.column_stack([np.arange(1, len(x) + 1), np.ones(len(x)), pos, r, np.zeros((len(x), 6))])
            np.savetxt(fh, data, fmt="%d %d %.15g %.15g %.15g %.15g %g %g %g %g %g %g")
        t0 = time.perf_counter()
        frame = read_dump(path)[-1]
        rows.append({"what": f"parse a {len(x)}-atom dump frame", "wall_s": time.perf_counter() - t0})
    t0 = time.perf_counter()
    import resource
    specimen_metrics(frame, ((0, side), (0, side)), 0.0, False, None, None, rdf_dr=0.02, tolerance=0.05)
    peak = resource.getrusage(resource.RUSAGE_SELF).ru_maxrss / 1024 ** 2
    rows.append({"what": f"all metrics of {len(x)} spheres", "wall_s": time.perf_counter() - t0, "peak_rss_gb": peak})
    from postproc.voronoi import cell_volumes
    m = 100_000
    t0 = time.perf_counter()
    cell_volumes(pos[:m], r[:m], ((0, side), (0, side), (0, side)))
    rows.append({"what": f"radical Voronoi cells of {m} spheres (LAMMPS in-process)", "wall_s": time.perf_counter() - t0})
    return rows


def main() -> int:
    rows = _postproc_rows()
    if not os.environ.get("SIEVEPACK_BENCH_SKIP_SOLVER"):
        rows = _solver_rows() + rows
    lines = [f"# sievepack benchmark ({time.strftime('%Y-%m-%d')}, {platform.node()}, {os.cpu_count()} cores)", "",
             "| what | wall (s) | solver (s) | steps | particle-steps/s | sievepack overhead | notes |",
             "|---|---|---|---|---|---|---|"]
    for r in rows:
        lines.append("| {} | {:.2f} | {} | {} | {} | {} | {} |".format(
            r["what"], r["wall_s"], f"{r['solver_s']:.2f}" if "solver_s" in r else "",
            r.get("steps", ""), f"{r['particle_steps_per_s']:.3g}" if r.get("particle_steps_per_s") else "",
            f"{r['overhead_pct']:.1f} %" if "overhead_pct" in r else "",
            ("stable" if r.get("stable") else "NOT stable") if "stable" in r else
            (f"peak RSS {r['peak_rss_gb']:.2f} GB" if "peak_rss_gb" in r else "")))
    text = "\n".join(lines) + "\n"
    print(text)
    out = REPO / "docs" / "bench.md"
    out.parent.mkdir(exist_ok=True)
    out.write_text(text)
    print(f"written to {out}")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())

"""The graded step's levers (docs/bench.md, The graded step): what each costs on the demo's Table 2 x20 cell
and on one twice as wide, on 1 and 2 ranks, and the demo run whole before and after the levers adopted.

Every lever is timed on the deck's first LEVER_BATCHES batches (the bed growing under falling spheres, where
ghosts and list builds cost most), each variant once per round, rounds interleaved so that a slow spell of
the machine touches every variant alike; the fastest round is kept. "before" is today's deck with the
parallel layout the demo had until these levers (newton off, `comm_modify mode multi`)."""
from __future__ import annotations

import json
import re
import shutil
import subprocess
import time
from concurrent.futures import ThreadPoolExecutor
from pathlib import Path

from postproc.analyze import analyze_spheres
from postproc.logparse import parse_log
from sievepack.deck import render_scene
from sievepack.engines import ENGINES
from sievepack.scene import REPO

SCENE = REPO / "scenes" / "table2-demo.toml"
CELLS = {"demo cell (0.2 m, 7700 spheres)": [],
         "twice as wide (0.4 m, 30800 spheres)": ["box.width=0.4", "box.depth=0.4", "particles.count=30800"]}
LEVER_BATCHES = 3
ROUNDS = 2
WHOLE_SEEDS = (17929, 17930, 17931)  # the demo's seed and the next two


def before(deck: str) -> str:
    """The deck with the parallel layout of the demo before this round: pairs across ranks computed on both."""
    out = deck.replace("newton          on off", "newton          off")
    out = out.replace("comm_modify     mode multi reduce/multi", "comm_modify     mode multi")
    if out == deck:
        raise RuntimeError("bench: the graded deck's layout lines have changed; update bench_graded.before")
    return out


def first_batches(deck: str, n: int) -> str:
    """Our deck through its first ``n`` batches, then quit."""
    out = re.sub(r"(?m)^variable\s+batch loop \d+$", f"variable        batch loop {n}", deck)
    out = re.sub(r"(?m)^(jump\s+SELF next_batch)$", r"\1\nquit", out, count=1)
    if len(re.findall(r"(?m)^quit$", out)) != 1:
        raise RuntimeError("bench: the deck's batch loop has changed; update bench_graded.first_batches")
    return out


def _collections(deck: str, ratio: float) -> str:
    """Neighbour collections of radius about ``ratio`` apart (the deck's: 2.5)."""
    found = re.search(r"(?m)^neigh_modify\s+collection/interval \d+ (.*)$", deck)
    cuts = [float(x) for x in found.group(1).split()]
    r_max = cuts[-1] / 2.0001
    r_min = float(re.search(r"(?m)^neighbor\s+(\S+)", deck).group(1))  # the skin is one smallest radius
    bounds, r = [], r_min * ratio
    while r < r_max:
        bounds.append(r)
        r *= ratio
    bounds.append(r_max)
    line = f"neigh_modify    collection/interval {len(bounds)} " + " ".join("%.6g" % (2.0001 * b) for b in bounds)
    return deck[:found.start()] + line + deck[found.end():]


def _one_wall(deck: str) -> str:
    """Timing only: one floor wall for every sphere, at the finest class's stiffness, for the 14 walls' cost."""
    out = re.sub(r"(?m)^fix\s+w_floor(\d+) .*\n", lambda m: m.group(0).replace(" class1 ", " all ")
                 if m.group(1) == "1" else "", deck)
    return out


def _no_sc(deck: str) -> str:
    """Timing only: the history line without S_c (no pair/local compute every 1000 steps)."""
    return re.sub(r"(?m)^(thermo_style\s+custom step time atoms ke) v_ncontacts v_sc$", r"\1", deck)


def _solve(run_dir: Path, np_ranks: int) -> dict:
    eng = ENGINES["lammps"]
    t0 = time.perf_counter()
    with eng.session() as env:
        proc = subprocess.run(eng.command(np_ranks), cwd=run_dir, env=env, capture_output=True, text=True)
    wall = time.perf_counter() - t0
    if proc.returncode != 0:
        raise RuntimeError(f"{run_dir}: lammps failed: {proc.stdout[-500:]} {proc.stderr[-500:]}")
    phases = parse_log((run_dir / eng.log).read_text()).phases
    return {"wall_s": wall, "phases": phases}


def _prepared(tmp: Path, name: str, sets: list[str], text_of) -> Path:
    d = tmp / name
    render_scene(SCENE, ["engine.name=lammps"] + sets, d)
    (d / "in.deposit").write_text(text_of((d / "in.deposit").read_text()))
    return d


def _row(lever: str, ranks: int, res: dict, n: int, specimens: int = 1) -> dict:
    b = res["phases"]["batches"]
    return {"lever": lever, "ranks": ranks, "specimens": specimens, "wall_s": res["wall_s"], "loop_s": b["wall_s"],
            "steps": b["steps"], "pair_s": b.get("pair_s"), "neigh_s": b.get("neigh_s"), "comm_s": b.get("comm_s"),
            "modify_s": b.get("modify_s"), "spheres": n}


def levers(tmp: Path) -> list[dict]:
    """Each lever on each cell's first LEVER_BATCHES batches (module comment)."""
    rows = []
    for cell, sets in CELLS.items():
        wide = bool(sets)
        first = lambda deck: first_batches(deck, LEVER_BATCHES)  # noqa: E731
        variants = {("before: newton off, comm mode multi", 2): lambda d: before(first(d)),
                    ("as rendered: newton on, reduce/multi", 2): first,
                    ("before: newton off, comm mode multi", 1): lambda d: before(first(d)),
                    ("as rendered: newton on, reduce/multi", 1): first}
        if not wide:
            variants.update({("collections of radius ratio 2 (4), not 2.5 (3)", 2): lambda d: _collections(first(d), 2.0),
                             ("timing only: one floor wall, not 14 (the class walls' cost)", 2): lambda d: _one_wall(first(d)),
                             ("timing only: no S_c on the history line (its cost)", 2): lambda d: _no_sc(first(d))})
        dirs = {key: _prepared(tmp, f"{'wide' if wide else 'demo'}-{i}", sets, edit)
                for i, (key, edit) in enumerate(variants.items())}
        n = json.loads(next(iter(dirs.values())).joinpath("plan.json").read_text())["batch"] * LEVER_BATCHES
        best: dict = {}
        for _ in range(ROUNDS):
            for (lever, ranks), d in dirs.items():
                r = _row(lever, ranks, _solve(d, ranks), n)
                if (lever, ranks) not in best or r["loop_s"] < best[(lever, ranks)]["loop_s"]:
                    best[(lever, ranks)] = r
        # two specimens side by side, one rank each: what a study of many points does with two cores
        pair_dirs = [dirs[("as rendered: newton on, reduce/multi", 1)]]
        twin = tmp / f"{'wide' if wide else 'demo'}-twin"
        shutil.copytree(pair_dirs[0], twin)
        t0 = time.perf_counter()
        with ThreadPoolExecutor(2) as pool:
            results = list(pool.map(lambda d: _solve(d, 1), [pair_dirs[0], twin]))
        both = time.perf_counter() - t0
        side = _row("two specimens side by side, 1 rank each (newton on)", 1, results[0], n, specimens=2)
        side["wall_s"], side["loop_s"] = both, max(r["phases"]["batches"]["wall_s"] for r in results)
        rows += [{**r, "cell": cell} for r in best.values()] + [{**side, "cell": cell}]
    return rows


def _specimen(run_dir: Path) -> dict:
    m = analyze_spheres(run_dir / "atoms.dump", json_out=run_dir / "metrics.json", plots=False)
    order = m.get("order") or {}
    return {"porosity_bulk": m.get("porosity_bulk"), "porosity_bulk_uncertainty": m.get("porosity_bulk_uncertainty"),
            "coordination_geometric": (m.get("coordination_geometric") or {}).get("coordination_mean"),
            "solid_fraction_core": order.get("solid_fraction_core")}


def whole_demo(tmp: Path, seeds=WHOLE_SEEDS) -> list[dict]:
    """The demo run whole on 2 ranks, before and as rendered, seed by seed (interleaved)."""
    rows = []
    for seed in seeds:
        for label, edit in (("before", before), ("as rendered", lambda d: d)):
            d = _prepared(tmp, f"whole-{label.replace(' ', '-')}-{seed}", [f"insertion.seed={seed}"], edit)
            res = _solve(d, 2)
            loop = sum(p["wall_s"] for p in res["phases"].values())
            steps = sum(p["steps"] for p in res["phases"].values())
            rows.append({"deck": label, "seed": seed, "wall_s": res["wall_s"], "loop_s": loop, "steps": steps,
                         "ms_per_step": 1e3 * loop / steps, **_specimen(d)})
    return rows


def graded_step(tmp: Path) -> dict:
    return {"levers": levers(tmp), "whole": whole_demo(tmp)}

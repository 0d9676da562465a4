"""Cost against N on today's deck (docs/bench.md, Cost against N today): mono and graded beds from 10^3 to 10^5
spheres, LAMMPS on 2 ranks, and the exponent of a power law fitted to each.

Mono: the base material in a periodic cell, all N spheres in one batch released on the floor, GROWTH_STEPS steps
(the spheres fall into a bed and touch). Graded: the demo's Table 2 x20 scene, its first GRADED_BATCHES batches
(a fifth of N each), the cost per step divided by the spheres present. The footprint grows with N, so a bed is
as deep at every N and only its width changes."""
from __future__ import annotations

import json
from pathlib import Path

import numpy as np

from sievepack.deck import render_scene
from sievepack.scene import REPO
from sievepack.studies.bench_graded import _solve, first_batches
from sievepack.studies.bench_settings import TODAY_GRADED_BATCHES as GRADED_BATCHES
from sievepack.studies.bench_settings import TODAY_GROWTH_STEPS as GROWTH_STEPS

MONO_N = (1000, 10_000, 100_000)
# the demo's cell and four and thirteen times its footprint: below the demo's 2.1 d_max period a Table 2 bed is
# narrower than two of its coarsest grains and its 14 classes no longer all get a sphere
GRADED_N = (7700, 30_800, 100_000)
RANKS = 2


def _mono(tmp: Path, n: int) -> dict:
    side = 0.3 * (n / 1000) ** 0.5
    d = tmp / f"mono-{n}"
    render_scene(None, [f"particles.count={n}", "engine.name=lammps", "box.sides=periodic", f"box.width={side:.6g}",
                        f"box.depth={side:.6g}", "insertion.batch_percent=100", "insertion.release=above_bed",
                        "insertion.gap=0", f"insertion.interval_steps={GROWTH_STEPS}"], d)
    deck = (d / "in.deposit").read_text()
    (d / "in.deposit").write_text(first_batches(deck, 1))
    b = _solve(d, RANKS)["phases"]["batches"]
    return {"bed": "mono", "n": n, "loop_s": b["wall_s"], "steps": b["steps"],
            "core_us_per_sphere_step": 1e6 * RANKS * b["wall_s"] / (n * b["steps"])}


def _graded(tmp: Path, n: int) -> dict:
    side = 0.2 * (n / 7700) ** 0.5
    d = tmp / f"graded-{n}"
    render_scene(REPO / "scenes" / "table2-demo.toml", [f"particles.count={n}", f"box.width={side:.6g}",
                                                         f"box.depth={side:.6g}"], d)
    plan = json.loads((d / "plan.json").read_text())
    (d / "in.deposit").write_text(first_batches((d / "in.deposit").read_text(), GRADED_BATCHES))
    b = _solve(d, RANKS)["phases"]["batches"]
    per_batch = b["steps"] / GRADED_BATCHES
    sphere_steps = sum(plan["batch"] * (k + 1) * per_batch for k in range(GRADED_BATCHES))
    return {"bed": "graded", "n": n, "loop_s": b["wall_s"], "steps": b["steps"],
            "core_us_per_sphere_step": 1e6 * RANKS * b["wall_s"] / sphere_steps}


def exponent(rows: list[dict]) -> float:
    """b of loop time ~ N^b, least squares in log-log over the rows of one bed."""
    n = np.log([r["n"] for r in rows])
    t = np.log([r["core_us_per_sphere_step"] * r["n"] for r in rows])
    return float(np.polyfit(n, t, 1)[0])


def cost_against_n(tmp: Path) -> dict:
    rows = [_mono(tmp, n) for n in MONO_N] + [_graded(tmp, n) for n in GRADED_N]
    fits = {bed: exponent([r for r in rows if r["bed"] == bed]) for bed in ("mono", "graded")}
    return {"ranks": RANKS, "rows": rows, "exponent": fits}


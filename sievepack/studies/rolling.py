"""`make study-rolling`: what rolling resistance mu_r does to a specimen, on both engines.

Cells, each the calibration cell of `[target]` for its soil (sievepack/target.py, cell_overrides):
the base scene's soil and protocol (mono r 0.0153 m, a fixed 4 m release) in a periodic cell; the
same soil released on the bed's top (the arrival where rolling, not impact, sets the packing); and
the Table 2 x20 specimen's (scenes/table2-rve.toml: released on the bed) at the fast preset, which
is what makes it affordable here. Per engine, mu_r and seed: bulk porosity with its interval, coordination,
the core's solid-like fraction, steps and solver time. Then the rolling spring's stiffness and dashpot
(LAMMPS only) on the base cell, to choose the defaults: what settles fastest without moving the packing.

Each finished run leaves a record in docs/rolling-runs.json (the accuracy study's records: the row,
the resolved scene, a digest of the deck's commands), so a fresh clone reuses it and reruns it only
when the deck it would render has changed. Results: docs/rolling.md and docs/rolling.png.
"""
from __future__ import annotations

import argparse
import math
import sys
import time
from concurrent.futures import ThreadPoolExecutor

import numpy as np

from sievepack.scene import REPO, load_scene, preset_overrides
from sievepack.studies import accuracy as A
from sievepack.studies.records import SUPERSEDED_MARK, SUPERSEDED_NOTE
from sievepack.studies.verdicts import t975
from sievepack.target import cell_overrides

MU_R = (0.0, 0.05, 0.1, 0.2, 0.4, 1.0)
SEEDS = (1, 2, 3)
GENTLE_SEEDS = (1, 2)
GENTLE = ["insertion.release=above_bed", "insertion.gap=0"]
SPRING = {"k_roll 0.3 k_t": ["material.rolling_stiffness=0.3"], "k_roll 3 k_t": ["material.rolling_stiffness=3"],
          "k_roll 10 k_t": ["material.rolling_stiffness=10"],
          "no dashpot": ["material.rolling_damping=0"],  # the default at the fast preset's step
          "dashpot 0.2 of critical": ["material.rolling_damping=0.2"]}
SPRING_MU_R = 0.4
METRICS = ["porosity_bulk", "coordination_mean", "order.solid_fraction_core"]
SHOWN = ["porosity_bulk_uncertainty"]


def study(scale: str = "full") -> dict:
    """The study as the accuracy study's machinery reads it: specimens, points in run order, seeds."""
    base_cell = cell_overrides(load_scene(None, []))
    t2 = str(REPO / "scenes" / "table2-rve.toml")
    t2_cell = cell_overrides(load_scene(t2, []))
    specimens, points = {}, []
    seeds = list(SEEDS) if scale == "full" else [1]
    for engine in ("lammps", "liggghts"):
        specimens[f"base-{engine}"] = {"scene": None, "set": base_cell + [f"engine.name={engine}"],
                                       "title": f"base soil, 4 m release, periodic cell ({engine})"}
        specimens[f"table2-{engine}"] = {"scene": t2, "set": t2_cell + preset_overrides("fast") + [f"engine.name={engine}"],
                                         "title": f"Table 2 x20, released on the bed, periodic cell, fast preset ({engine})"}
    # the base soil released on the bed's top with no gap: the arrival where rolling, not impact, decides
    specimens["gentle-lammps"] = {"scene": None, "set": base_cell + GENTLE + ["engine.name=lammps"],
                                  "title": "base soil released on the bed, periodic cell (lammps)"}
    if scale == "quick":
        for sp in specimens.values():
            sp["set"] = [s for s in sp["set"] if not s.startswith("particles.count=")] + ["particles.count=300"]
    for mu in (MU_R if scale == "full" else (0.0, 1.0)):
        for engine in ("lammps", "liggghts"):
            points.append(_point(f"base-{engine}", mu))
    for mu in (MU_R if scale == "full" else ()):
        points.append({**_point("gentle-lammps", mu), "seeds": list(GENTLE_SEEDS)})
    for name, sets in (SPRING.items() if scale == "full" else ()):
        points.append({"specimen": "base-lammps", "name": name.replace(" ", "_"), "knob": name, "mu_r": SPRING_MU_R,
                       "set": [f"material.rolling_friction={SPRING_MU_R:g}"] + sets, "seeds": [1]})
    # the graded cell last: a run costs 4-5 min of one core, 8x the mono cell's
    for engine in ("lammps", "liggghts"):
        for mu in (MU_R if scale == "full" else ((0.0,) if engine == "lammps" else ())):
            points.append(_point(f"table2-{engine}", mu))
    return {"name": "rolling", "scale": scale, "seeds": seeds, "metrics": METRICS, "shown": SHOWN,
            "specimens": specimens, "points": points}


def _point(specimen: str, mu: float) -> dict:
    return {"specimen": specimen, "name": f"mu_r-{mu:g}", "knob": f"mu_r {mu:g}", "mu_r": mu,
            "set": [] if mu == 0 else [f"material.rolling_friction={mu:g}"]}


def run(st: dict, jobs: int = 2) -> list[dict]:
    """Every point and seed, reused from its directory or record where it can be; records written as runs finish."""
    records = A.read_records(st)
    # seed by seed, as the accuracy study runs: a study cut short has every point once before any twice
    seeds = sorted({s for p in st["points"] for s in A.seeds_of(st, p)})
    todo = [(p, s) for s in seeds for p in st["points"] if s in A.seeds_of(st, p)]
    rows = []

    def one(item):
        p, s = item
        return p, s, A.run_point(st, p, s, records)

    with ThreadPoolExecutor(max_workers=max(1, jobs)) as pool:
        for p, s, (row, rec) in pool.map(one, todo):
            rows.append({**row, "mu_r": p["mu_r"]})
            if rec:
                records[A.record_key(p, s)] = rec
                A.write_records(st, records)
            print(f"rolling: {p['specimen']} {p['knob']} seed {s}: porosity {row.get('porosity_bulk')}", file=sys.stderr)
    return rows


# What happened to a point that has no record, as measured (kept here so the report says it, not "not run")
FINDINGS = {("table2-lammps", "mu_r-0.4"): "with the rolling dashpot of 0.5 of critical at the fast step "
                                           "it did not settle on 2 seeds: S_c flat at 0.035 and 0.043 from 110k to "
                                           "200k steps, kinetic energy 3e-8 J; the dashpot at the fast step was the "
                                           "cause (docs/physics.md, Rolling resistance); without it: `make "
                                           "study-rolling` runs it"}


def _mu_r_of_row(st: dict, row: dict) -> float:
    return next(p["mu_r"] for p in st["points"] if p["specimen"] == row["specimen"] and p["name"] == row["point"])


def _stats(rows: list[dict], key: str):
    v = [r[key] for r in rows if r.get(key) is not None]
    if not v:
        return None, None
    return float(np.mean(v)), (float(np.std(v, ddof=1)) if len(v) > 1 else None)


def _paired(rows: list[dict], specimen: str, point: str, key: str = "porosity_bulk"):
    """The change from mu_r 0 seed by seed: mean of p(mu_r, s) - p(0, s) over the seeds both have, its 95 %
    half-width (t over the differences) and how many seeds. A seed draws the same grains and batches at
    every mu_r, so a cell whose core is thin (a coarse grain more or less in it moves its porosity by 0.02)
    shows mu_r's effect sharper in the differences than in the means."""
    def by_seed(name):
        return {r["seed"]: r[key] for r in rows if r["specimen"] == specimen and r["point"] == name and r["stable"]
                and r.get(key) is not None}

    here, zero = by_seed(point), by_seed("mu_r-0")
    d = [here[s] - zero[s] for s in sorted(set(here) & set(zero))]
    if not d:
        return None, None, 0
    hw = t975(len(d) - 1) * float(np.std(d, ddof=1)) / math.sqrt(len(d)) if len(d) > 1 else None
    return float(np.mean(d)), hw, len(d)


def _f(x, spec=".4f"):
    return "n/a" if x is None else f"{x:{spec}}"


def report(st: dict, rows: list[dict], spent_s: float | None) -> str:
    solver_h = sum(r.get("wall_s") or 0 for r in rows) / 3600
    lines = ["# Rolling resistance: what mu_r does to a specimen", "",
             f"`make study-rolling` (sievepack/studies/rolling.py) on {time.strftime('%Y-%m-%d')}: {len(rows)} runs, "
             f"{solver_h:.2f} solver hours on one rank each" + (f", {spent_s / 60:.0f} min of wall time" if spent_s else "")
             + ". Records: docs/rolling-runs.json (a fresh clone reuses them). Definitions: docs/metrics.md; "
             "mu_r: docs/physics.md, Rolling resistance.", "",
             "Bulk porosity is the core box's (2 d_max clear of floor and surface), mean over seeds, with the seed "
             "standard deviation and the mean of the runs' own 95 % half-widths. Coordination counts sphere pairs "
             "in contact; solid-like is the core's q6 fraction (docs/metrics.md, Order).", "",
             "The change from mu_r 0 is paired by seed: the mean over seeds of this mu_r's porosity minus mu_r 0's "
             "for the same seed (the same grains and batches), +- its 95 % half-width (t over the differences).", "",
             "| cell | engine | mu_r | seeds | bulk porosity | seed std | run's 95 % half-width | change from mu_r 0 "
             "(paired) | coordination | solid-like (core) | steps | solver (s) |",
             "|---|---|---|---|---|---|---|---|---|---|---|---|"]
    mu_points = [p for p in st["points"] if p["name"].startswith("mu_r-")]
    for p in mu_points:
        cell, engine = p["specimen"].split("-")
        rs = [r for r in rows if r["specimen"] == p["specimen"] and r["point"] == p["name"] and r["stable"]]
        if not rs:
            why = FINDINGS.get((p["specimen"], p["name"]), "not measured: `make study-rolling` runs it")
            lines.append(f"| {cell} | {engine} | {p['mu_r']:g} | 0 | {why} | | | | | | | |")
            continue
        n, sd = _stats(rs, "porosity_bulk")
        hw, _ = _stats(rs, "porosity_bulk_uncertainty")
        z, _ = _stats(rs, "coordination_mean")
        q, _ = _stats(rs, "order.solid_fraction_core")
        dm, dhw, dn = _paired(rows, p["specimen"], p["name"])
        change = "-" if p["mu_r"] == 0 else "n/a: no seed run at both" if not dn else \
            f"{dm:+.4f}" + (f" +- {dhw:.4f}" if dhw is not None else "") + f" ({dn})"
        old = sum(1 for r in rs if r.get("superseded"))
        seeds = f"{len(rs)}" + (f" ({old}{SUPERSEDED_MARK})" if old else "")
        lines.append(f"| {cell} | {engine} | {p['mu_r']:g} | {seeds} | {_f(n)} | {_f(sd)} | {_f(hw)} | {change} | "
                     f"{_f(z, '.2f')} | "
                     f"{_f(q, '.3f')} | {np.mean([r['steps'] for r in rs]):.0f} | {np.mean([r['wall_s'] for r in rs]):.0f} |")
    if any(r.get("superseded") for r in rows):
        lines += ["", f"Seeds (n{SUPERSEDED_MARK}): n of them " + SUPERSEDED_NOTE[3:]]
    unclaimed = sorted({r["specimen"].split("-")[0] for r in rows if r.get("porosity_bulk_uncertainty") is None
                        and r.get("porosity_bulk") is not None})
    for cell in unclaimed:  # why a cell's runs claim no interval of their own, in a run's own words
        said = [n for r in rows if r["specimen"].startswith(cell + "-")
                and (n := (r.get("notes") or {}).get("porosity_bulk_uncertainty"))]
        why = next((n for n in said if not n.startswith("the run claimed")), said[0] if said else "no reason recorded")
        lines += ["", f"Run's 95 % half-width n/a on the {cell} cell: {why}. Its seed standard deviation and the "
                  "change paired by seed are its intervals."]
    shared = sorted({(r["specimen"], _mu_r_of_row(st, r)) for r in rows if "inflated" in (r.get("wall_s_note") or "")})
    cpu = sum(1 for r in rows if "CPU time" in (r.get("wall_s_note") or ""))
    if shared or cpu:
        lines += ["", f"Solver time: {cpu} LAMMPS runs shared the machine with other runs or were paused while it was measured; their rows count the "
                  "solver's CPU time (from the runner, or for older runs from the log: loop times x CPU use), not the "
                  "wall clock"
                  + ("; LIGGGHTS prints no CPU share, so these rows count a wall clock inflated by other runs: "
                     + ", ".join(f"{sp} mu_r {mu:g}" for sp, mu in shared) if shared else "") + "."]
    spring = [p for p in st["points"] if not p["name"].startswith("mu_r-")]
    if spring:
        ref = [r for r in rows if r["specimen"] == "base-lammps" and r["point"] == f"mu_r-{SPRING_MU_R:g}" and r["seed"] == 1]
        lines += ["", f"## The rolling spring and dashpot (LAMMPS, base cell, mu_r {SPRING_MU_R:g}, seed 1)", "",
                  "Against the default at the paper's step (k_roll = k_t, a rolling dashpot of 0.5 of critical) on the "
                  "same seed:", "",
                  "| rolling spring | bulk porosity | coordination | steps | solver (s) | stable |", "|---|---|---|---|---|---|"]
        for r in ref:
            lines.append(f"| default: k_roll k_t, dashpot 0.5 of critical | {_f(r['porosity_bulk'])} | {_f(r['coordination_mean'], '.2f')} | "
                         f"{r['steps']} | {r['wall_s']:.0f} | yes |")
        for p in spring:
            for r in (r for r in rows if r["specimen"] == "base-lammps" and r["point"] == p["name"]):
                lines.append(f"| {p['knob']} | {_f(r['porosity_bulk'])} | {_f(r['coordination_mean'], '.2f')} | "
                             f"{r['steps']} | {_f(r['wall_s'], '.0f')} | {'yes' if r['stable'] else 'no: ' + r['failed']} |")
    lines += ["", "![bulk porosity against mu_r](rolling.png)", ""]
    return "\n".join(lines)


def plot(st: dict, rows: list[dict], path) -> None:
    import matplotlib.pyplot as plt

    fig, ax = plt.subplots(figsize=(6.5, 4.2))
    for specimen, style in (("base-lammps", "o-"), ("base-liggghts", "s--"), ("gentle-lammps", "D-"),
                            ("table2-lammps", "^-"), ("table2-liggghts", "v--")):
        pts = [p for p in st["points"] if p["specimen"] == specimen and p["name"].startswith("mu_r-")]
        xs, ys, es = [], [], []
        for p in pts:
            rs = [r for r in rows if r["specimen"] == specimen and r["point"] == p["name"] and r["stable"]]
            n, sd = _stats(rs, "porosity_bulk")
            if n is not None:
                xs.append(max(p["mu_r"], 0.01))
                ys.append(n)
                es.append(sd or 0.0)
        if xs:
            ax.errorbar(xs, ys, yerr=es, fmt=style, capsize=3, label=st["specimens"][specimen]["title"])
    ax.set_xscale("log")
    ax.set_xlabel("rolling resistance mu_r (mu_r 0 drawn at 0.01)")
    ax.set_ylabel("bulk porosity (core box)")
    ax.legend(fontsize=7)
    ax.grid(alpha=0.3)
    fig.tight_layout()
    fig.savefig(path, dpi=120)
    plt.close(fig)


def main(argv: list[str] | None = None) -> int:
    ap = argparse.ArgumentParser(prog="python -m sievepack.studies.rolling", description=__doc__.splitlines()[0])
    ap.add_argument("--scale", choices=["full", "quick"], default="full")
    ap.add_argument("--jobs", type=int, default=2)
    ap.add_argument("--report", action="store_true", help="write the documents from the records and runs there are; run nothing")
    args = ap.parse_args(argv)
    st = study(args.scale)
    t0 = time.perf_counter()
    if args.report:
        rows = [{**row, "mu_r": _mu_r_of_row(st, row)} for row in A.collect(st, A.read_records(st))[0]]
    else:
        rows = run(st, args.jobs)
    docs = REPO / "docs" if args.scale == "full" else REPO / "docs" / "rolling-quick"
    docs.mkdir(parents=True, exist_ok=True)
    plot(st, rows, docs / "rolling.png")
    (docs / "rolling.md").write_text(report(st, rows, None if args.report else time.perf_counter() - t0))
    print(f"wrote {(docs / 'rolling.md').relative_to(REPO)}")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())

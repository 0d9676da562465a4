"""docs/bench.md from the parts `make bench` measured (sievepack/studies/bench.py keeps them in
docs/bench-parts.json): the tables and the prose around them, nothing measured here."""
from __future__ import annotations

import math
import os
import platform
import time

import numpy as np

from sievepack.studies.bench_settings import (GROWTH_N, GROWTH_STEPS, NEIGHBOUR_BATCHES, SCALING_N, SCALING_RANKS,
                                              TODAY_GRADED_BATCHES, TODAY_GROWTH_STEPS)


def _scaling_lines(scaling: dict) -> list[str]:
    lines = ["## Scaling", ""]
    rows = scaling.get("rows") or []
    if len(rows) < 2 or any(r["status"] != "0" for r in rows):
        return lines + [scaling.get("note", "not measured: the Slurm runs failed"), ""]
    one, two = rows
    eff = one["wall_s"] / (2 * two["wall_s"])
    steps = scaling["demo_steps"]
    lines += ["Measured through Slurm on this machine (`sievepack run --emit slurm`, the Table 2 x20 cell's first "
              f"{NEIGHBOUR_BATCHES} batches, LAMMPS, `sbatch` on the single-node cluster of tests/cluster):", "",
              "| ranks | wall (s) | core-us per sphere-step | parallel efficiency | |", "|---|---|---|---|---|",
              f"| 1 | {one['wall_s']:.1f} | {one['us_per_sphere_step']:.2f} | 1 | measured |",
              f"| 2 | {two['wall_s']:.1f} | {two['us_per_sphere_step']:.2f} | {eff:.2f} | measured |", "",
              f"Projected time of a Table 2 x20 specimen of the demo's protocol, {steps:.3g} steps (the demo's plan: "
              "batches, landing and 20 checks; the step count is set by the fall and the time step, not by N), "
              f"from {one['us_per_sphere_step']:.2f} core-us per sphere-step. Assumptions: cost per sphere-step flat "
              "in N (measured O(N) above); parallel efficiency the measured 2-rank one compounded per doubling "
              f"({eff:.2f}^log2(P), pessimistic) or ideal (1); nodes of the same cores; rows under 2000 spheres a rank "
              "are marked: there the ghost shell of the coarse grains is most of a subdomain and neither holds.", "",
              "| N | ranks | spheres a rank | hours, ideal | hours, compounded | |", "|---|---|---|---|---|---|"]
    for n in SCALING_N:
        for p in SCALING_RANKS:
            core_h = one["us_per_sphere_step"] * 1e-6 * n * steps / 3600
            lines.append(f"| {n:.0e} | {p} | {n // p} | {core_h / p:.2f} | {core_h / (p * eff ** math.log2(p)):.2f} | "
                         f"projected{'; under 2000 a rank' if n / p < 2000 else ''} |")
    return lines + [""]


def _phase_table(label: str, phases: dict) -> list[str]:
    rows = []
    for name, p in phases.items():
        if not p["steps"]:
            continue
        builds = p.get("neighbor_builds") or 0
        rows.append(f"| {label} | {name} | {p['wall_s']:.2f} | {p['steps']} | {1e3 * p['wall_s'] / p['steps']:.4f} | "
                    f"{builds} | {p['steps'] / builds if builds else float('nan'):.1f} | {p.get('dangerous_builds', 0)} | "
                    f"{p.get('pair_s', 0):.2f} | {p.get('neigh_s', 0):.2f} |")
    return rows


def _mean(xs):
    xs = [x for x in xs if x is not None]
    return (float(np.mean(xs)), float((max(xs) - min(xs)) / 2)) if xs else (None, None)


def _pm(xs, spec=".3f"):
    m, s = _mean(xs)
    if m is None:
        return "n/a"
    return f"{m:{spec}}" if len([x for x in xs if x is not None]) == 1 else f"{m:{spec}} +- {s:{spec}}"


def document(cmp_small: dict, cmp_base: dict, cmp_lammps: dict, cmp_graded: dict, neighbour: list[dict],
             scaling: dict, skins: list[dict], bins: list[dict], grow: list[dict], post: list[dict], took: float, dates: dict,
             styles: dict | None = None, graded_step: dict | None = None, yade: dict | None = None,
             grow_today: dict | None = None) -> str:
    lines = [f"# sievepack benchmark ({time.strftime('%Y-%m-%d')}, {platform.node()}, {os.cpu_count()} cores)", "",
             f"`make bench` (sievepack/studies/bench.py) took {took / 60:.1f} min (its parts' sum). Every number below is from "
             "this machine; the machine is shared, so the ratios (measured minutes apart) hold better than the "
             "absolute times. LIGGGHTS 3.8 (Debian) and LAMMPS (PyPI) as installed by `make setup`. The parts' results "
             "are kept in docs/bench-parts.json; `python -m sievepack.studies.bench --part NAME` measures one part again. "
             "Measured: " + ", ".join(f"{k} {v}" for k, v in sorted(dates.items())) + ".", ""]
    if yade:
        lines += yade_lines(yade)
    if graded_step:
        lines += graded_step_lines(graded_step)
    if grow_today:
        lines += growth_today_lines(grow_today)
    if styles:
        lines += styles_lines(styles)
    lines += ["## Ours against a plain hand-written deck", "",
             "The plain deck (written by the benchmark from our rendered deck, sievepack/studies/bench.py): the same "
             "contact law, gravity, walls, local damping and batches, for the same number of steps; a fixed domain "
             "one largest diameter above the insertion region, a skin of one mean radius (LAMMPS' SI default of 1 mm "
             "rebuilds the lists nearly every step at these impact speeds, most builds dangerous), no stability ratio, "
             "no stop, one dump at the end. Ours adds the S_c computes, the checks, the contact dump, the "
             "lid, the run statistics and the analysis of the specimen (included in its wall time).", ""]
    lines += ["| protocol | ours: ranks | wall (s) | plain: ranks | wall (s) | ours / plain | target |", "|---|---|---|---|---|---|---|"]
    compared = (cmp_small, cmp_base, cmp_lammps, cmp_graded)
    for c, target in zip(compared, ("<= 0.65", "ours <= 60 s", "ours <= 60 s, ours / plain <= 1.0", "ours / plain <= 1.0")):
        ow, _ = _mean([r["ours_wall_s"] for r in c["rows"]])
        pw, _ = _mean([r["plain_wall_s"] for r in c["rows"]])
        lines.append(f"| {c.get('protocol', 'base')}, N {c['n']}, {c.get('engine', 'liggghts')} ({len(c['rows'])} seed(s)) | "
                     f"{c['ours_np']} | {ow:.1f} | {c['plain_np']} | {pw:.1f} | {ow / pw:.2f} | {target} |")
    lines += ["", "### Per phase", "",
              "| deck | phase | loop (s) | steps | ms/step | neighbour builds | steps/build | dangerous | pair (s) | "
              "neighbour lists (s) |", "|---|---|---|---|---|---|---|---|---|---|"]
    for c in compared:
        r, eng, what = c["rows"][0], c.get("engine", "liggghts"), c.get("protocol", "base")
        lines += _phase_table(f"ours {eng} {what} N {c['n']}, {c['ours_np']} rank(s), seed {r['seed']}", r["ours_phases"])
        lines += _phase_table(f"plain {eng} {what} N {c['n']}, {c['plain_np']} rank(s), seed {r['seed']}", r["plain_phases"])
    lines += ["", "The plain deck has no stop: its landing row is our landing and settling together.", "",
              "### The same specimen", "",
              "Bulk measures of both specimens, by the same analysis (mean +- half the range over seeds). The deck "
              "changes of this round (the lid and the lower top, the skin) move only the neighbour bins and lists, "
              "which reorders force sums and so changes the realisation, not the physics. One seed each here; the "
              "seed spread of this protocol is in docs/accuracy.md (base, default).", "",
              "| protocol | deck | core porosity | coordination (from positions) | solid-like fraction (core) | solid-like fraction |",
              "|---|---|---|---|---|---|"]
    for c in (cmp_base, cmp_lammps, cmp_graded):  # the N 1000 bed is 2.5 diameters deep: no core box
        for deck in ("ours", "plain"):
            rs = [r[deck] for r in c["rows"]]
            lines.append(f"| {c.get('protocol', 'base')}, N {c['n']}, {c.get('engine', 'liggghts')} | {deck} | {_pm([r['porosity_bulk'] for r in rs])} | "
                         f"{_pm([r['coordination_mean'] for r in rs], '.2f')} | "
                         f"{_pm([r['solid_fraction_core'] for r in rs])} | {_pm([r['solid_fraction'] for r in rs])} |")
    lines += ["", "## Neighbour lists by grading", "",
              f"LAMMPS on {neighbour[0]['np'] if neighbour else 2} ranks, periodic cells released on the bed, the first "
              f"{NEIGHBOUR_BATCHES} batches of our deck (sievepack/studies/bench.py, NEIGHBOUR_GRADINGS): as rendered (`neighbor "
              "multi` with collections of radius about 2.5x apart where the radii span more than that, else `bin`; "
              "sievepack/plan.py, `neighbor_collections`), with one bin grid (`bin`), and with `multi` at one "
              "collection per size class. Cost in core-microseconds per sphere-step of the batch phase.", "",
              "| grading | r_max / r_min | deck | collections | wall (s) | us per sphere-step | pair (s) | neighbour "
              "lists (s) | comm (s) | fixes (s) | vs as rendered |", "|---|---|---|---|---|---|---|---|---|---|---|"]
    rendered = {g["grading"]: g["wall_s"] for g in neighbour if g["variant"] == "as rendered"}
    for g in neighbour:
        ph = g["phases"]
        lines.append(f"| {g['grading']} | {g['radius_ratio']:.1f} | {g['variant']} | "
                     f"{g['collections'] if g['variant'] == 'as rendered' else '-'} | {g['wall_s']:.1f} | "
                     f"{g['us_per_sphere_step']:.2f} | {ph['pair_s']:.1f} | {ph['neigh_s']:.1f} | {ph['comm_s']:.1f} | "
                     f"{ph['modify_s']:.1f} | {g['wall_s'] / rendered[g['grading']]:.2f} |")
    lines += [""] + _scaling_lines(scaling)
    lines += ["## Skin", "", "Our deck, base protocol at N 1000, 1 rank, the skin as a multiple of the smallest "
              "radius (the default is `SKIN_RADII` in sievepack/plan.py). Bins are LAMMPS' default, half the "
              "neighbour cutoff.", "",
              "| skin (r_min) | skin (m) | wall (s) | batches: ms/step | builds | settling: ms/step | builds | dangerous |",
              "|---|---|---|---|---|---|---|---|"]
    for s in skins:
        b, st = s["phases"]["batches"], s["phases"]["settling"]
        dang = sum(p.get("dangerous_builds", 0) for p in s["phases"].values())
        lines.append(f"| {s['skin_r_min']} | {s['skin_m']:.4g} | {s['wall_s']:.1f} | {1e3 * b['wall_s'] / b['steps']:.4f} | "
                     f"{b['neighbor_builds']} | {1e3 * st['wall_s'] / max(st['steps'], 1):.4f} | {st['neighbor_builds']} | {dang} |")
    lines += ["", "## Neighbour bins", "", "Our deck, base protocol at N 1000, 1 rank, skin 1 r_min, the bin size "
              "(`neigh_modify binsize`) as a multiple of the solvers' default, half the neighbour cutoff "
              "(d_max + skin)/2.", "",
              "| bins (x default) | bin (m) | wall (s) | batches: ms/step | settling: ms/step |", "|---|---|---|---|---|"]
    for b in bins:
        ba, st = b["phases"]["batches"], b["phases"]["settling"]
        lines.append(f"| {b['bin_default']} | {b['bin_m']:.4g} | {b['wall_s']:.1f} | {1e3 * ba['wall_s'] / ba['steps']:.4f} | "
                     f"{1e3 * st['wall_s'] / max(st['steps'], 1):.4f} |")
    lines += ["", "## Cost against N, ranks and damping", "",
              f"Our deck cut after its first batch: all N spheres released on the floor at the batch solid fraction "
              f"and run {GROWTH_STEPS} steps (they fall into a bed and touch). The footprint grows with N, so the bed "
              "is equally deep at every N. Microseconds of loop time per sphere per step: flat means O(N).", "",
              "| N | engine | ranks | local damping | loop (s) | us per sphere-step |", "|---|---|---|---|---|---|"]
    for g in grow:
        lines.append(f"| {g['n']} | {g['engine']} | {g['np']} | {'yes' if g['damped'] else 'no'} | {g['loop_s']:.2f} | "
                     f"{g['us_per_particle_step']:.3f} |")
    lines += [""] + _damping_lines(grow)
    lines += ["", "## Post-processing", "",
              "The whole command on a jittered lattice (the target: at most 20 s for 10^6 spheres). The radical "
              "Voronoi tessellation, the longest part, runs as two z slabs on processes of their own from the moment "
              "the core box is known, beside the other metrics; each slab is tessellated in a container cut a halo "
              "(3 d_max) beyond its spheres, not in the whole bed's, where the halo's outer cells reached across the "
              "empty rest of it (a slab of 530 000 spheres: 14 s in the bed's container, 7 s in its own; the same cell "
              "volumes to 1e-15). Before (2026-12-18): 27.1 s, 25.7 s without plots.", "",
              "| what | wall (s) | peak RSS (GB) | ok |", "|---|---|---|---|"]
    for p in post:
        lines.append(f"| {p['what']} | {p['wall_s']:.1f} | {p['peak_rss_gb']:.2f} | {'yes' if p['ok'] else 'NO ' + p['err']} |")
    return "\n".join(lines) + "\n"




def styles_lines(st: dict) -> list[str]:
    """The pair style and per-step levers: round 3's deck against today's, and each lever's cost."""
    rows = st["rows"]
    old = [r["round3_wall_s"] / r["round3_steps"] for r in rows]
    new = [r["today_wall_s"] / r["today_steps"] for r in rows]
    ratio = [n / o for n, o in zip(new, old)]
    lines = ["## Pair styles and per-step levers", "",
             f"The base protocol at N {st['n']} (mono r 0.0153 m, 2 % batches from 4 m, S_c <= 0.01), LAMMPS on one "
             "rank each: round 3's deck (`pair_style granular` with `hooke`, `linear_history`, `damping mass_velocity`; "
             "three plane walls per class) and today's (`pair_style gran/hooke/history` with the same constants; the "
             "walled box as one `region` of `fix wall/gran/region`), the two decks of a seed run side by side on the "
             "two cores. Time per step, so that equal steps compare (the stop ends each run on its own step).", "",
             "| seed | round 3: wall (s) | steps | today: wall (s) | steps | today / round 3, per step |",
             "|---|---|---|---|---|---|"]
    for r, q in zip(rows, ratio):
        lines.append(f"| {r['seed']} | {r['round3_wall_s']:.1f} | {r['round3_steps']} | {r['today_wall_s']:.1f} | "
                     f"{r['today_steps']} | {q:.3f} |")
    m_new = float(np.mean(new))
    lines += ["", f"Today's deck takes **{np.mean(ratio):.2f}** of round 3's time per step (seeds {min(ratio):.2f}-"
              f"{max(ratio):.2f}; target <= 0.6), {1e6 * m_new / st['n']:.3f} us per sphere-step. Against the paper's "
              "own code: its section above, measured in one run.", "",
              "The same specimen (bulk measures by the same analysis; coordination from positions):", "",
              "| seed | deck | core porosity | coordination | solid-like fraction (core) |", "|---|---|---|---|---|"]
    for r in rows:
        for deck in ("round3", "today"):
            m = r[deck]
            lines.append(f"| {r['seed']} | {'round 3' if deck == 'round3' else 'today'} | {_num(m['porosity_bulk'])} | "
                         f"{_num(m['coordination_mean'], '.2f')} | {_num(m['solid_fraction_core'])} |")
    for key, label in (("porosity_bulk", "core porosity"), ("coordination_mean", "coordination"),
                       ("solid_fraction_core", "solid-like fraction (core)")):
        a = [r["round3"][key] for r in rows if r["round3"][key] is not None]
        b = [r["today"][key] for r in rows if r["today"][key] is not None]
        if a and b:
            lines.append(f"| mean +- seed std | {label} | round 3 {np.mean(a):.4f} +- {np.std(a, ddof=1) if len(a) > 1 else 0:.4f} | "
                         f"today {np.mean(b):.4f} +- {np.std(b, ddof=1) if len(b) > 1 else 0:.4f} | |")
    base = next(x for x in st["levers"] if x["lever"].startswith("as rendered"))
    lines += ["", f"### Each lever on the settled specimen ({st['n']} spheres, {st['levers'][0]['steps']} steps, "
              "the fastest of three runs each)", "",
              "The specimen of seed 1 read back from its restart file with the deck's own physics blocks (contact "
              "law, gravity, walls, damping, integration) and run on; one lever moved at a time. Section times are "
              "LAMMPS' own (per rank, the slowest).", "",
              "| lever | ranks x threads | loop (s) | over as rendered | Pair (s) | Modify (s) | Comm (s) | "
              "us per sphere-step x cores |", "|---|---|---|---|---|---|---|---|"]
    for x in st["levers"]:
        lines.append(f"| {x['lever']} | {x['ranks']} x {x['threads']} | {x['loop_s']:.2f} | {x['loop_s'] / base['loop_s']:.2f} | "
                     f"{_num(x['pair_s'], '.2f')} | {_num(x['modify_s'], '.2f')} | {_num(x['comm_s'], '.2f')} | "
                     f"{x['us_per_sphere_step'] * x['threads']:.3f} |")
    g0 = next(x for x in st["graded_levers"] if x["lever"].startswith("as rendered"))
    lines += ["", f"### The same levers on the Table 2 x20 cell (its first {NEIGHBOUR_BATCHES} batches, periodic, "
              "`pair_style granular`: per-pair stiffness)", "",
              "| lever | ranks | loop (s) | over as rendered | Pair (s) | Neigh (s) | Modify (s) | Comm (s) |",
              "|---|---|---|---|---|---|---|---|"]
    for x in st["graded_levers"]:
        lines.append(f"| {x['lever']} | {x['ranks']} | {x['loop_s']:.2f} | {x['loop_s'] / g0['loop_s']:.2f} | "
                     f"{_num(x['pair_s'], '.2f')} | {_num(x['neigh_s'], '.2f')} | {_num(x['modify_s'], '.2f')} | "
                     f"{_num(x['comm_s'], '.2f')} |")
    lines.append("")
    return lines


def _num(x, spec=".4f"):
    return "n/a" if x is None else f"{x:{spec}}"


def _damping_lines(grow: list[dict]) -> list[str]:
    out = ["Local damping's share of a step, 1 rank (damped over undamped loop time, minus 1):", ""]
    for engine in ("liggghts", "lammps"):
        for n in GROWTH_N:
            d = [g for g in grow if g["engine"] == engine and g["n"] == n and g["np"] == 1]
            on = next((g["loop_s"] for g in d if g["damped"]), None)
            off = next((g["loop_s"] for g in d if not g["damped"]), None)
            if on and off:
                out.append(f"- {engine}, N {n}: +{100 * (on / off - 1):.0f} %"
                           + (" (`fix damping/cundall`)" if engine == "lammps" else " (`fix addforce` of atom-style variables)"))
    return out


def yade_lines(y: dict) -> list[str]:
    """sievepack against the paper's code, both times from one run (sievepack/studies/bench_yade.py)."""
    a, o = y["yade"], y["ours"]
    per = lambda r: 1e3 * r["wall_s"] / r["steps"]  # noqa: E731
    return ["## Against the paper's code", "",
            f"The base protocol at N {y['n']} (seed {y['seed']}), one run: YADE {a['version']} (Debian, one thread, "
            "studies/yade/base_protocol.py, our own script of the paper's Table 1 and Section 3) and then "
            "`sievepack run --np 1` of the same scene (LAMMPS). Times are the solvers' own: YADE's `O.run`, "
            "LAMMPS' loop; each run stops on its own step, so they compare per step.", "",
            "| code | solver (s) | steps | dt (s) | ms per step | us per sphere-step | whole process (s) | core porosity | coordination |",
            "|---|---|---|---|---|---|---|---|---|",
            f"| YADE | {a['wall_s']:.1f} | {a['steps']} | {a['dt']:.3g} | {per(a):.4f} | {1e3 * per(a) / y['n']:.3f} | "
            f"{a['whole_s']:.1f} | {_num(a.get('porosity_bulk'))} | {_num(a.get('coordination'), '.2f')} |",
            f"| sievepack | {o['wall_s']:.1f} | {o['steps']} | {o.get('dt', float('nan')):.3g} | {per(o):.4f} | "
            f"{1e3 * per(o) / y['n']:.3f} | {o['whole_s']:.1f} | {_num(o.get('porosity_bulk'))} | "
            f"{_num(o.get('coordination'), '.2f')} |", "",
            f"sievepack takes **{y['per_step_ratio']:.2f}** of YADE's time per step (target <= 0.33). "
            "`python -m sievepack.studies.bench --part yade` measures it again (it installs Debian's `yade` where "
            "it is missing; `make setup` never does).", ""]


def graded_step_lines(g: dict) -> list[str]:
    """The graded step's levers and the demo run whole before and after them (sievepack/studies/bench_graded.py)."""
    lines = ["## The graded step", "",
             "Each lever on the first 3 batches of the demo's Table 2 x20 cell (periodic, `pair_style granular`: "
             "per-pair stiffness) and of one twice as wide, the fastest of two interleaved rounds. \"before\" is the "
             "deck with the layout it had until this lever (newton off, `comm_modify mode multi`); \"as rendered\" "
             "computes a pair across two ranks once (`newton on off`) and ghosts a fine sphere only as far as its "
             "own and smaller collections reach (`comm_modify mode multi reduce/multi`). Rows marked \"timing only\" "
             "change the physics and are there to price a part of the deck, not to be used.", "",
             "| cell | lever | ranks | loop (s) | over before, same ranks | Pair (s) | Neigh (s) | Comm (s) | Modify (s) |",
             "|---|---|---|---|---|---|---|---|---|"]
    rows = g["levers"]
    for r in rows:
        ref = next((x for x in rows if x["cell"] == r["cell"] and x["ranks"] == r["ranks"]
                    and x["lever"].startswith("before") and x["specimens"] == 1), None)
        over = f"{r['loop_s'] / ref['loop_s']:.2f}" if ref and r["specimens"] == 1 else "-"
        lever = r["lever"]
        if r["specimens"] == 2:
            solo = next(x for x in rows if x["cell"] == r["cell"] and x["ranks"] == 2 and x["lever"].startswith("as rendered"))
            lever += (f": both in {r['wall_s']:.1f} s, against {2 * solo['loop_s']:.1f} s for two in turn on 2 ranks "
                      f"({r['wall_s'] / (2 * solo['loop_s']):.2f})")
        lines.append(f"| {r['cell']} | {lever} | {r['ranks']} | {r['loop_s']:.2f} | {over} | {_num(r['pair_s'], '.2f')} | "
                     f"{_num(r['neigh_s'], '.2f')} | {_num(r['comm_s'], '.2f')} | {_num(r['modify_s'], '.2f')} |")
    whole = g["whole"]
    lines += ["", "### The demo whole, before and as rendered", "",
              "`make demo`'s scene on 2 ranks, its seed and the next two, the two decks of a seed one after the other. "
              "The layout reorders force sums, so a seed's two runs are two realisations of the same physics: they "
              "are compared by their statistics.", "",
              "| seed | deck | loop (s) | steps | ms per step | core porosity | coordination (from positions) | solid-like fraction (core) |",
              "|---|---|---|---|---|---|---|---|"]
    for r in whole:
        lines.append(f"| {r['seed']} | {r['deck']} | {r['loop_s']:.1f} | {r['steps']} | {r['ms_per_step']:.4f} | "
                     f"{_num(r['porosity_bulk'])} | {_num(r['coordination_geometric'], '.2f')} | "
                     f"{_num(r['solid_fraction_core'])} |")
    out = {}
    for deck in ("before", "as rendered"):
        rs = [r for r in whole if r["deck"] == deck]
        out[deck] = {k: np.array([r[k] for r in rs], dtype=float) for k in
                     ("loop_s", "ms_per_step", "porosity_bulk", "coordination_geometric")}
    b, a = out["before"], out["as rendered"]
    sd = lambda x: float(np.std(x, ddof=1)) if len(x) > 1 else 0.0  # noqa: E731
    lines += ["", f"Per step the demo as rendered takes **{a['ms_per_step'].mean() / b['ms_per_step'].mean():.2f}** of "
              f"before (seeds {min(a['ms_per_step'] / b['ms_per_step']):.2f}-{max(a['ms_per_step'] / b['ms_per_step']):.2f}); "
              f"its solver time {a['loop_s'].mean():.1f} s against {b['loop_s'].mean():.1f} s "
              f"({a['loop_s'].mean() / b['loop_s'].mean():.2f}, the stop falling on each run's own step; target <= 0.7). "
              f"Core porosity {a['porosity_bulk'].mean():.4f} +- {sd(a['porosity_bulk']):.4f} against "
              f"{b['porosity_bulk'].mean():.4f} +- {sd(b['porosity_bulk']):.4f}, coordination "
              f"{a['coordination_geometric'].mean():.2f} +- {sd(a['coordination_geometric']):.2f} against "
              f"{b['coordination_geometric'].mean():.2f} +- {sd(b['coordination_geometric']):.2f} (mean +- seed std).", ""]
    return lines


def growth_today_lines(g: dict) -> list[str]:
    out = ["## Cost against N today", "",
           f"Today's LAMMPS deck on {g['ranks']} ranks (sievepack/studies/bench_growth.py): mono, all N spheres "
           f"released on the floor of a periodic cell and run {TODAY_GROWTH_STEPS} steps; graded, the demo's Table 2 x20 "
           f"scene's first {TODAY_GRADED_BATCHES} batches. The footprint grows with N, so the bed is as deep at every N.", "",
           "| bed | N | loop (s) | steps | core-us per sphere-step |", "|---|---|---|---|---|"]
    for r in g["rows"]:
        out.append(f"| {r['bed']} | {r['n']} | {r['loop_s']:.2f} | {r['steps']} | {r['core_us_per_sphere_step']:.3f} |")
    e = g["exponent"]
    out += ["", f"Time per step grows as N^{e['mono']:.2f} (mono) and N^{e['graded']:.2f} (graded), least squares "
            "in log-log over the rows above (1 would be cost flat per sphere).", ""]
    return out

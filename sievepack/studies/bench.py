"""`make bench`: sievepack's deck against a plain hand-written one, the skin, the damping's cost, cost
against N, and the post-processing of 10^6 spheres. Writes docs/bench.md.

Every figure is a measurement on this machine in one run of this module; compare the ratios, which
hold on a shared machine, more than the absolute times, which do not.

The plain deck is written here from a rendered sievepack deck: its physics blocks as they are
(contact law, gravity, walls, local damping, integration) and nothing of sievepack's own: a fixed
domain one largest diameter above the insertion region, a skin of one mean radius, the same
batches run for the same steps, no S_c, no stop, one atom dump at the end. It is the simplest
correct hand-written deck of the same protocol, and it is analysed like ours, so the specimens
can be compared too.
"""
from __future__ import annotations

import argparse
import json
import os
import re
import subprocess
import sys
import tempfile
import time
from pathlib import Path

import numpy as np

from postproc.analyze import analyze_spheres
from postproc.logparse import parse_log
from sievepack.deck import render_scene
from sievepack.engines import ENGINES
from sievepack.plan import deck_plan, plan_cost
from sievepack.runner import run_scene
from sievepack.scene import REPO, load_scene
from sievepack.studies import bench_doc, bench_graded, bench_growth, bench_yade
from sievepack.studies.bench_graded import first_batches as _first_batches
from sievepack.studies.bench_settings import GROWTH_N, GROWTH_STEPS, NEIGHBOUR_BATCHES, SCALING_N, SCALING_RANKS

# The plain deck's skin: one mean radius, the usual hand-written choice. LAMMPS' SI default (1 mm) is
# no choice at all here: at the base case's 9 m/s impacts a sphere moves 0.8 mm per step, so with it
# nearly every step rebuilds and most builds are dangerous (N 200: 206020 of 226908, 7.7x our time).
PLAIN_SKIN_RADII = 1.0
KEEP_BLOCKS = ("contact law", "gravity", "size-class groups", "walls", "local damping", "integration")
SKIN_SWEEP = (0.25, 0.5, 1.0, 2.0)  # in smallest radii
BIN_SWEEP = (0.5, 1.0, 2.0)  # bin size over the solvers' default, half the neighbour cutoff (d_max + skin)


def _blocks(deck: str) -> dict[str, str]:
    """A rendered deck's '# --- name' blocks by name (the text up to the next block)."""
    parts = re.split(r"(?m)^(?=# --- )", deck)
    return {re.match(r"# --- ([^:(,]+)", p).group(1).strip(): p for p in parts if p.startswith("# --- ")}


def plain_deck(deck: str, plan: dict, total_steps: int) -> str:
    """The plain deck of the protocol a rendered sievepack deck runs, for ``total_steps`` steps in all."""
    b = plan["box"]
    engine = plan["engine"]
    top = plan["ins"]["zhi"] + 2 * plan["ins"]["r_max"]
    if plan["ins"]["release"] == "above_bed":
        top += plan["ins"]["zbase_cap"]
    head = [f"# plain {engine} deck written by sievepack.studies.bench: same physics and batches, none of sievepack's extras",
            "atom_style      " + ("sphere" if engine == "lammps" else "granular"), "atom_modify     map array",
            f"boundary        {'p p' if plan['periodic'] else 'f f'} f", "newton          off",
            "comm_modify     vel yes" if engine == "lammps" else "communicate     single vel yes",
            "units           si", "processors      * * 1",
            f"region          domain block 0 {b['width']:.10g} 0 {b['depth']:.10g} 0 {top:.10g} units box",
            f"create_box      {plan['k'] if engine == 'lammps' else plan['ntypes']} domain",
            f"neighbor        {PLAIN_SKIN_RADII * float(np.mean(plan['sizes']['radii'])):.6g} bin",
            "neigh_modify    delay 0", ""]
    if plan.get("soft_particles"):
        head.insert(-1, "soft_particles  yes")
    blocks = _blocks(deck)
    body = []
    for name, text in blocks.items():
        if name.startswith(KEEP_BLOCKS):
            body.append("\n".join(ln for ln in text.splitlines() if "check/timestep/gran" not in ln))
    # the timestep and soft_particles lines sit in the contact block already; above-bed batches need zbase
    loop_steps = plan["n_batches"] * plan["interval_steps"]
    batches = ["thermo_style    custom step atoms ke", "thermo          1000", "thermo_modify   lost warn norm no", "",
               f"variable        batch loop {plan['n_batches']}", "label           next_batch"]
    if plan["ins"]["release"] == "above_bed":
        batches += [ln for ln in blocks["deposition"].splitlines() if ln.startswith("variable        z")]
    batches += [f"include         {plan['batch_include']}", f"run             {plan['interval_steps']}",
                f"print           \"SIEVEPACK BATCH ${{batch}} OF {plan['n_batches']}\"", "next            batch",
                "jump            SELF next_batch", f"run             {max(total_steps - loop_steps, 1)}",
                "print           \"SIEVEPACK STABLE\"",
                "dump            d_atoms all custom 1 atoms.dump id type x y z radius vx vy vz fx fy fz",
                # positions at full precision, as ours: rounded to 6 digits, pairs 1e-5 apart read as touching
                "dump_modify     d_atoms sort id " + ("format float %.15g" if engine == "lammps" else
                                                      "format \"%d %d" + " %.15g" * 4 + " %.9g" * 6 + "\""),
                "run             0", "print           \"SIEVEPACK END\""]
    return "\n".join(head + body + batches) + "\n"


def _solve(run_dir: Path, engine: str, np_ranks: int, extra: list[str] | None = None) -> tuple[float, dict]:
    """Run a deck in place (``extra``: more words for the solver's command line); wall time (s) and the
    phases of its log."""
    eng = ENGINES[engine]
    t0 = time.perf_counter()
    with eng.session() as env:
        proc = subprocess.run(eng.command(np_ranks) + (extra or []), cwd=run_dir, env=env, capture_output=True,
                              text=True)
    wall = time.perf_counter() - t0
    if proc.returncode != 0:
        raise RuntimeError(f"{run_dir}: {engine} failed: {proc.stdout[-500:]} {proc.stderr[-500:]}")
    return wall, parse_log((run_dir / eng.log).read_text()).phases


def _specimen(run_dir: Path) -> dict:
    """Bulk measures of a plain run's specimen, by the same analysis as ours."""
    m = analyze_spheres(run_dir / "atoms.dump", json_out=run_dir / "metrics.json", plots=False)
    return _measures(m)


def _measures(m: dict) -> dict:
    """Bulk measures that mean the same for both decks: the plain deck writes no contact dump, so
    coordination is counted from positions for both (`coordination_geometric`)."""
    order = m.get("order") or {}
    return {"porosity_bulk": m.get("porosity_bulk"),
            "coordination_mean": (m.get("coordination_geometric") or {}).get("coordination_mean"),
            "solid_fraction_core": order.get("solid_fraction_core"), "solid_fraction": order.get("solid_fraction")}


def compare_plain(tmp: Path, n: int, seeds, ours_np: int, plain_np: int, engine: str = "liggghts",
                  scene: str | None = None, protocol: str = "base") -> dict:
    """Ours (``ours_np`` ranks) and the plain deck (``plain_np``) at N = n, per seed: the base protocol,
    or ``scene`` (relative to the repository)."""
    rows = []
    path = REPO / scene if scene else None
    for seed in seeds:
        sets = [f"particles.count={n}", f"insertion.seed={seed}", f"engine.name={engine}"]
        t0 = time.perf_counter()
        res = run_scene(path, sets, out=tmp / f"ours-{n}-s{seed}", np_ranks=ours_np, progress=False)
        ours_wall = time.perf_counter() - t0
        ours = json.loads((tmp / f"ours-{n}-s{seed}" / "metrics.json").read_text())
        plain_dir = tmp / f"plain-{n}-s{seed}"
        render_scene(path, sets, plain_dir)
        plan = json.loads((plain_dir / "plan.json").read_text())
        (plain_dir / "in.deposit").write_text(plain_deck((plain_dir / "in.deposit").read_text(), plan, res["steps"]))
        plain_wall, plain_phases = _solve(plain_dir, engine, plain_np)
        rows.append({"seed": seed, "ours_wall_s": ours_wall, "ours_solver_s": res["wall_s"], "steps": res["steps"],
                     "ours_phases": ours["phases"], "plain_wall_s": plain_wall, "plain_phases": plain_phases,
                     "ours": _measures(ours), "plain": _specimen(plain_dir), "stable": res["stable"]})
    return {"n": n, "engine": engine, "ours_np": ours_np, "plain_np": plain_np, "rows": rows, "protocol": protocol}


def _edited_deck(d: Path, n: int, edit) -> dict:
    """Render our deck at N = n into ``d`` and rewrite in.deposit with ``edit(deck, plan)``; returns the plan."""
    render_scene(None, [f"particles.count={n}"], d)
    plan = json.loads((d / "plan.json").read_text())
    (d / "in.deposit").write_text(edit((d / "in.deposit").read_text(), plan))
    return plan


def _skin_edit(k: float):
    """Deck edit: the skin at k smallest radii."""
    return lambda deck, plan: re.sub(r"(?m)^neighbor\s+\S+ bin", f"neighbor        {k * min(plan['sizes']['radii']):.6g} bin",
                                     deck)


def _default_bin(plan: dict) -> float:
    return 0.5 * (2.0 * max(plan["sizes"]["radii"]) + plan["skin"])


def _bin_edit(k: float):
    """Deck edit: the neighbour bins at k times the solvers' default size."""
    def edit(deck: str, plan: dict) -> str:
        out = re.sub(r"(?m)^neigh_modify\s+delay 0\s*$", f"neigh_modify    delay 0 binsize {k * _default_bin(plan):.6g}",
                     deck)
        if "binsize" not in out:
            raise RuntimeError("bench: the deck's neigh_modify line has changed; update _bin_edit")
        return out
    return edit


def _sweep(tmp: Path, n: int, label: str, values, edit_for, describe) -> list[dict]:
    """Our deck at N = n on 1 rank (LIGGGHTS), once per value, edited by ``edit_for(value)``; ``describe(value,
    plan)`` gives the row's own keys."""
    out = []
    for k in values:
        plan = _edited_deck(tmp / f"{label}-{k}", n, edit_for(k))
        wall, phases = _solve(tmp / f"{label}-{k}", "liggghts", 1)
        out.append({**describe(k, plan), "wall_s": wall, "phases": phases})
    return out


def skin_sweep(tmp: Path, n: int = 1000) -> list[dict]:
    """Our deck at N = n on 1 rank with the skin at several multiples of the smallest radius."""
    return _sweep(tmp, n, "skin", SKIN_SWEEP, _skin_edit,
                  lambda k, plan: {"skin_r_min": k, "skin_m": k * min(plan["sizes"]["radii"])})


def bin_sweep(tmp: Path, n: int = 1000) -> list[dict]:
    """Our deck at N = n on 1 rank with the neighbour bins at several multiples of the default size."""
    return _sweep(tmp, n, "bins", BIN_SWEEP, _bin_edit, lambda k, plan: {"bin_default": k, "bin_m": k * _default_bin(plan)})


# The neighbour lists on three gradings (mono, Table 2, the wide sand), LAMMPS on 2 ranks, periodic
# cells released on the bed: the deck as rendered against `neighbor bin` and against `multi` with one
# collection per size class, each run through its first NEIGHBOUR_BATCHES batches.
NEIGHBOUR_GRADINGS = {
    "mono": (None, ["box.sides=periodic", "box.width=0.25", "box.depth=0.25", "particles.count=5000",
                    "insertion.release=above_bed", "insertion.gap=0", "insertion.batch_percent=20"]),
    "Table 2 x20": ("scenes/table2-rve.toml", []),
    # a cell 3.2 d_max wide: in the 2.1 d_max one a batch's coarse grains do not fit its region side by side
    "wide sand x20": ("scenes/table2-rve.toml", ["gsd.table=../data/well-graded-wide.csv", "material.youngs_modulus=5e8",
                                                "box.width=0.3", "box.depth=0.3"]),
}


def _neighbour_variants(deck: str) -> dict[str, str]:
    """The rendered deck, and the same with one bin grid, and with one collection per size class."""
    per_class = re.sub(r"(?m)^neigh_modify\s+collection/interval .*\n", "", deck)
    single = re.sub(r"(?m)^comm_modify\s+mode multi\n", "", per_class)
    single = re.sub(r"(?m)^(neighbor\s+\S+) multi$", r"\1 bin", single)
    out = {"as rendered": deck, "bin": single}
    if per_class != deck:
        out["multi, a collection per class"] = per_class
    return out


def neighbour_lists(tmp: Path, np_ranks: int = 2) -> list[dict]:
    """Wall time and the solver's sections per grading and neighbour method (module comment above)."""
    out = []
    for grading, (scene, sets) in NEIGHBOUR_GRADINGS.items():
        d = tmp / re.sub(r"\W+", "-", grading)
        render_scene(REPO / scene if scene else None, ["engine.name=lammps"] + sets, d)
        plan = json.loads((d / "plan.json").read_text())
        deck = _first_batches((d / "in.deposit").read_text(), NEIGHBOUR_BATCHES)
        for variant, text in _neighbour_variants(deck).items():
            (d / "in.deposit").write_text(text)
            wall, phases = _solve(d, "lammps", np_ranks)
            b = phases["batches"]
            spheres = plan["batch"] * sum(range(1, NEIGHBOUR_BATCHES + 1))  # spheres present, summed over the batches
            out.append({"grading": grading, "variant": variant, "np": np_ranks, "wall_s": wall,
                        "radius_ratio": max(plan["sizes"]["radii"]) / min(plan["sizes"]["radii"]),
                        "collections": len(plan["neighbor_collections"]) or 1, "n": plan["batch"] * NEIGHBOUR_BATCHES,
                        "us_per_sphere_step": 1e6 * b["wall_s"] * np_ranks / (spheres * plan["interval_steps"]),
                        "phases": b})
    return out


# Round 3's LAMMPS deck against today's, side by side: the base protocol at STYLE_N on one core each,
# the two decks of a seed running at the same time on the two cores, so both see the same machine.
STYLE_N = 2000
STYLE_SEEDS = (1, 2, 3)
LEVER_STEPS = 20000
LEVER_REPEATS = 3  # each lever's fastest of this many runs


def round3_deck(deck: str) -> str:
    """Round 3's LAMMPS deck from one rendered with engine.pair_style = granular: the walled box's region
    walls back as three plane fixes per class (zplane with the lid, xplane, yplane), as it was."""
    out = plane_walls(deck)
    if "wall/gran/region" in out or "pair_style      granular" not in out:
        raise RuntimeError("bench: the deck's walls or pair style have changed; update round3_deck")
    return out


def plane_walls(deck: str) -> str:
    """A walled box's region walls as three plane fixes per class; a periodic cell's deck as it is."""
    region = re.search(r"(?m)^region\s+walls block 0 (\S+) 0 (\S+) 0 (\S+) side in units box\n", deck)
    if region is None:
        return deck
    width, depth, height = region.groups()
    out = deck.replace(region.group(0), "")

    def planes(m):
        name, group, law = m.groups()
        return "\n".join(f"fix             w_{axis[0]}{name} {group} wall/gran {law} {axis} 0.0 {top}"
                         for axis, top in (("zplane", height), ("xplane", width), ("yplane", depth)))
    return re.sub(r"(?m)^fix\s+w_box(\d+) (class\d+) wall/gran/region (.*) region walls$", planes, out)


def _run_pair(jobs: list[tuple[Path, str, int, list[str] | None]]) -> list[tuple[float, dict]]:
    """Solve decks two at a time (one per core); each job is (dir, engine, ranks, extra command-line words)."""
    from concurrent.futures import ThreadPoolExecutor

    def one(job):
        d, engine, ranks, extra = job
        return _solve(d, engine, ranks, extra)
    with ThreadPoolExecutor(max_workers=2) as pool:
        return list(pool.map(one, jobs))


def pair_styles(tmp: Path) -> dict:
    """The base protocol at STYLE_N, 1 rank, per seed: round 3's deck (pair granular, plane walls) and
    today's (gran/hooke/history, region walls), run side by side; wall, steps, phases, the specimens."""
    rows = []
    for seed in STYLE_SEEDS:
        sets = [f"particles.count={STYLE_N}", f"insertion.seed={seed}"]
        old, new = tmp / f"round3-s{seed}", tmp / f"today-s{seed}"
        render_scene(None, sets + ["engine.pair_style=granular"], old)
        (old / "in.deposit").write_text(round3_deck((old / "in.deposit").read_text()))
        render_scene(None, sets, new)
        (w_old, ph_old), (w_new, ph_new) = _run_pair([(old, "lammps", 1, None), (new, "lammps", 1, None)])
        rows.append({"seed": seed, "round3_wall_s": w_old, "today_wall_s": w_new,
                     "round3_steps": _steps(ph_old), "today_steps": _steps(ph_new),
                     "round3_phases": ph_old, "today_phases": ph_new,
                     "round3": _specimen(old), "today": _specimen(new)})
    return {"n": STYLE_N, "rows": rows, "restart": str(tmp / "today-s1" / "specimen.restart")}


def _steps(phases: dict) -> int:
    return sum(p["steps"] for p in phases.values())


def _settled_deck(restart: Path, deck: str) -> str:
    """A rendered deck's physics blocks read onto a settled specimen, run for LEVER_STEPS steps."""
    keep = [b for name, b in _blocks(deck).items() if name.startswith(KEEP_BLOCKS)]
    body = "\n".join(keep)
    return "\n".join([f"read_restart    {restart}", "comm_modify     vel yes",
                      re.search(r"(?m)^neighbor .*$", deck).group(0), "neigh_modify    delay 0", body,
                      "thermo          1000", f"run             {LEVER_STEPS}", ""])


def _lever_variants(deck: str) -> dict[str, tuple[str, list[str] | None, int]]:
    """The settled-bed deck as rendered and with one lever moved: (deck, extra lmp words, ranks)."""
    granular = deck.replace("pair_style      gran/hooke/history 229500 114750 0 0 0.3249196962 1\npair_coeff      * *",
                            "pair_style      granular\npair_coeff      1 1 hooke 229500 0 tangential linear_history "
                            "114750 0 0.3249196962 damping mass_velocity")
    if granular == deck:
        raise RuntimeError("bench: the base scene's pair style line has changed; update _lever_variants")
    run = re.compile(r"(?m)^run\s+\d+$")
    return {
        "as rendered (gran/hooke/history, region walls)": (deck, None, 1),
        "pair granular (round 3)": (granular, None, 1),
        "plane walls, three fixes (round 3)": (plane_walls(deck), None, 1),
        "no local damping (its cost)": (deck.replace("fix             local_damping", "#fix local_damping"), None, 1),
        "neigh_modify delay 10 every 1 check yes": (run.sub(lambda m: "neigh_modify    delay 10 every 1 check yes\n"
                                                            + m.group(0), deck), None, 1),
        "atom_modify sort 0 (no spatial sort)": (run.sub(lambda m: "atom_modify     sort 0 0.0\n" + m.group(0), deck),
                                                 None, 1),
        "2 MPI ranks": (deck, None, 2),
        "1 rank, 2 OpenMP threads (gran/hooke/history/omp)": (deck, ["-sf", "omp", "-pk", "omp", "2"], 1),
    }


def levers(tmp: Path, restart: str) -> list[dict]:
    """Per-step cost of each lever on the settled base specimen (STYLE_N spheres), LEVER_STEPS steps each."""
    d = tmp / "render"
    render_scene(None, [f"particles.count={STYLE_N}"], d)
    deck = _settled_deck(Path(restart), (d / "in.deposit").read_text())
    variants = _lever_variants(deck)
    best: dict[str, dict] = {}
    for rep in range(LEVER_REPEATS):  # round robin, so a slow spell of the machine touches every lever alike
        for name, (text, extra, ranks) in variants.items():
            run_dir = tmp / f"{re.sub(r'[^a-z0-9]+', '-', name.lower())[:40]}-{rep}"
            run_dir.mkdir()
            (run_dir / "in.deposit").write_text(text)
            wall, phases = _solve(run_dir, "lammps", ranks, extra)
            ph = next(iter(phases.values()))
            row = {"lever": name, "ranks": ranks, "threads": 2 if extra else 1, "wall_s": wall, "loop_s": ph["wall_s"],
                   "pair_s": ph.get("pair_s"), "neigh_s": ph.get("neigh_s"), "modify_s": ph.get("modify_s"),
                   "comm_s": ph.get("comm_s"), "steps": ph["steps"],
                   "us_per_sphere_step": 1e6 * ph["wall_s"] * ranks / (STYLE_N * ph["steps"])}
            if name not in best or row["loop_s"] < best[name]["loop_s"]:
                best[name] = row
    return list(best.values())


def graded_levers(tmp: Path) -> list[dict]:
    """The same levers on the Table 2 x20 cell (periodic, released on the bed, pair granular): its first
    NEIGHBOUR_BATCHES batches as rendered on 2 ranks, on 1, without the spatial sort, with a delayed list check."""
    scene, sets = NEIGHBOUR_GRADINGS["Table 2 x20"]
    d = tmp / "graded"
    render_scene(REPO / scene, ["engine.name=lammps"] + sets, d)
    plan = json.loads((d / "plan.json").read_text())
    deck = _first_batches((d / "in.deposit").read_text(), NEIGHBOUR_BATCHES)
    first_run = re.compile(r"(?m)^(variable\s+batch loop \d+)$")
    variants = {"as rendered, 2 MPI ranks": (deck, 2), "1 rank": (deck, 1),
                "pair_style hybrid, a gran/hooke/history per class pair, 2 ranks": (hybrid_deck(deck), 2),
                "atom_modify sort 0 (no spatial sort), 2 ranks": (first_run.sub(r"atom_modify     sort 0 0.0\n\1", deck), 2),
                "neigh_modify delay 10 every 1 check yes, 2 ranks":
                    (first_run.sub(r"neigh_modify    delay 10 every 1 check yes\n\1", deck), 2)}
    spheres = plan["batch"] * sum(range(1, NEIGHBOUR_BATCHES + 1))
    out = []
    for name, (text, ranks) in variants.items():
        (d / "in.deposit").write_text(text)
        wall, phases = _solve(d, "lammps", ranks)
        b = phases["batches"]
        out.append({"lever": name, "ranks": ranks, "wall_s": wall, "loop_s": b["wall_s"], "pair_s": b.get("pair_s"),
                    "neigh_s": b.get("neigh_s"), "modify_s": b.get("modify_s"), "comm_s": b.get("comm_s"),
                    "steps": b["steps"], "us_per_sphere_step": 1e6 * b["wall_s"] * ranks / (spheres * plan["interval_steps"])})
    return out


def hybrid_deck(deck: str) -> str:
    """A graded deck's law as `pair_style hybrid` of one gran/hooke/history per class pair (the specialised
    style, per-pair stiffness by instance) in place of pair granular's pair_coeff per class pair."""
    law = re.compile(r"(?m)^pair_coeff\s+(\d+) (\d+) hooke (\S+) (\S+) tangential linear_history (\S+) (\S+) (\S+) "
                     r"damping mass_velocity$")
    coeffs = law.findall(deck)
    if not coeffs:
        raise RuntimeError("bench: the deck's pair_coeff lines have changed; update hybrid_deck")
    styles = " ".join(f"gran/hooke/history {kn} {kt} {gn} {float(gn) * float(xg):.10g} {mu} 1"
                      for _, _, kn, gn, kt, xg, mu in coeffs)
    out = re.sub(r"(?m)^pair_style\s+granular$", f"pair_style      hybrid {styles}", deck)
    out = law.sub("", out)
    lines = "\n".join(f"pair_coeff      {i} {j} gran/hooke/history {k + 1}" for k, (i, j, *_) in enumerate(coeffs))
    # the substyles' single() lacks p1-p3 under hybrid's numbering: the tangential columns repeat x1 - x2
    out = out.replace(" p1 p2 p3 dx dy dz dist", " dx dy dz dx dy dz dist")
    return out.replace("timestep", lines + "\ntimestep", 1)


def styles(tmp: Path) -> dict:
    """Round 3's deck against today's on the base protocol, then each lever on its settled specimen."""
    cmp = pair_styles(tmp)
    return {**cmp, "levers": levers(tmp, cmp["restart"])}




def slurm_scaling(tmp: Path) -> dict:
    """The Table 2 x20 cell's first NEIGHBOUR_BATCHES batches submitted through Slurm on 1 and 2 ranks
    (tests/cluster/slurm-up.sh brings up a single-node Slurm); the cost per sphere-step from each."""
    from sievepack.cluster import emit_run, read_marker, submit, wait_for  # deferred: only this part submits jobs

    up = subprocess.run(["bash", str(REPO / "tests" / "cluster" / "slurm-up.sh")], capture_output=True, text=True)
    if up.returncode != 0:
        return {"rows": [], "note": f"not measured: no Slurm here ({(up.stdout + up.stderr).strip()[-200:]})"}
    rows = []
    for np_ranks in (1, 2):
        d = tmp / f"slurm-{np_ranks}"
        script = emit_run(REPO / "scenes" / "table2-rve.toml", ["engine.name=lammps"], out=d, np_ranks=np_ranks)
        (d / "in.deposit").write_text(_first_batches((d / "in.deposit").read_text(), NEIGHBOUR_BATCHES))
        if not wait_for(submit(script), 900):
            raise RuntimeError(f"bench: {script} did not end within 900 s")
        marker = read_marker(d)
        plan = json.loads((d / "plan.json").read_text())
        spheres = plan["batch"] * sum(range(1, NEIGHBOUR_BATCHES + 1))
        wall = marker["end"] - marker["start"]
        rows.append({"np": np_ranks, "status": marker["status"], "wall_s": wall,
                     "us_per_sphere_step": 1e6 * wall * np_ranks / (spheres * plan["interval_steps"])})
    demo = deck_plan(load_scene(REPO / "scenes" / "table2-demo.toml"))
    return {"rows": rows, "demo_steps": plan_cost(demo) / demo["n"], "demo_n": demo["n"]}


def _truncated(deck: str) -> str:
    """Our deck up to and including its first batch run: the per-step cost of the deck as rendered."""
    lines, out = deck.splitlines(), []
    for ln in lines:
        out.append(ln)
        if ln.startswith("run ") and "pre yes" in ln:
            break
    return "\n".join(out) + "\n"


def _undamped(deck: str) -> str:
    """The same deck with its local damping block's commands commented out."""
    blocks = _blocks(deck)
    damp = next((t for name, t in blocks.items() if name.startswith("local damping")), "")
    return deck.replace(damp, "\n".join("# " + ln if ln and not ln.startswith("#") else ln for ln in damp.splitlines())
                        + "\n") if damp else deck


def growth(tmp: Path) -> list[dict]:
    """Per-step cost of our deck against N, both engines, 1 and 2 ranks, with and without local damping.

    One batch of all N spheres on the floor at the batch solid fraction (released on the bed), run
    GROWTH_STEPS steps: the spheres fall into a bed and touch, so pair forces and damping have work.
    The footprint grows with N, so the bed's depth is the same at every N.
    """
    out = []
    for n in GROWTH_N:
        side = 0.3 * (n / 1000) ** 0.5
        for engine in ("liggghts", "lammps"):
            d = tmp / f"growth-{engine}-{n}"
            render_scene(None, [f"particles.count={n}", f"engine.name={engine}", f"box.width={side:.6g}",
                                f"box.depth={side:.6g}", "insertion.batch_percent=100", "insertion.release=above_bed",
                                "insertion.gap=0", f"insertion.interval_steps={GROWTH_STEPS}"], d)
            full = (d / "in.deposit").read_text()
            for np_ranks in (1, 2):
                for damped in (True, False):
                    if not damped and np_ranks == 2:
                        continue
                    (d / "in.deposit").write_text(_truncated(full if damped else _undamped(full)))
                    wall, phases = _solve(d, engine, np_ranks)
                    loop = phases["batches"]["wall_s"]
                    out.append({"n": n, "engine": engine, "np": np_ranks, "damped": damped, "loop_s": loop,
                                "us_per_particle_step": 1e6 * loop / (n * GROWTH_STEPS)})
    return out


def _peak_tree_rss(proc: subprocess.Popen, every_s: float = 0.05) -> int:
    """Largest sum of resident memory (bytes) over ``proc`` and its descendants, sampled until it ends.

    The Voronoi slabs run in child processes beside the parent, so the parent's own peak alone
    would understate what the command needs.
    """
    page = os.sysconf("SC_PAGE_SIZE")
    peak = 0
    while proc.poll() is None:
        parents, rss = {}, {}
        for d in Path("/proc").iterdir():
            if not d.name.isdigit():
                continue
            try:
                stat = (d / "stat").read_text()
                fields = stat[stat.rindex(")") + 2:].split()
                parents[int(d.name)], rss[int(d.name)] = int(fields[1]), int(fields[21]) * page
            except (OSError, ValueError, IndexError):
                continue  # a process that ended while being read
        tree, grew = {proc.pid}, True
        while grew:
            new = {p for p, pp in parents.items() if pp in tree} - tree
            tree |= new
            grew = bool(new)
        peak = max(peak, sum(rss.get(p, 0) for p in tree))
        time.sleep(every_s)
    return peak


def analyze_big(tmp: Path, n: int = 1_000_000) -> list[dict]:
    """`sievepack analyze --spheres` of n spheres (a jittered lattice), the whole command, with and without plots."""
    side = int(round(n ** (1 / 3)))
    g = (np.arange(side) + 0.5) * 1.0
    x, y, z = (a.ravel() for a in np.meshgrid(g, g, g, indexing="ij"))
    pos = np.column_stack([x, y, z]) + np.random.default_rng(0).normal(0, 0.02, (len(x), 3))
    path = tmp / "big.csv"
    np.savetxt(path, np.column_stack([pos, np.full(len(x), 0.5)]), fmt="%.9g", delimiter=",", header="x,y,z,r",
               comments="")
    rows = []
    for extra in ([], ["--no-plots"]):
        out = tmp / f"big{''.join(extra)}"
        # walls a little outside the lattice, so that no jittered sphere is cut by them
        lo, hi = "-0.1", str(side + 0.1)
        cmd = [sys.executable, "-m", "sievepack.cli", "analyze", "--spheres", str(path), "--box", lo, hi, lo, hi, lo,
               "--metrics", str(out / "metrics.json")] + extra
        out.mkdir()
        t0 = time.perf_counter()
        proc = subprocess.Popen(cmd, stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True, cwd=REPO)
        peak = _peak_tree_rss(proc)
        _, err = proc.communicate()
        wall = time.perf_counter() - t0
        rows.append({"what": f"sievepack analyze --spheres, {len(x)} spheres{' ' + ' '.join(extra) if extra else ''}",
                     "wall_s": wall, "peak_rss_gb": peak / 1024 ** 3, "ok": proc.returncode == 0,
                     "err": err[-300:] if proc.returncode else ""})
    return rows


PARTS = REPO / "docs" / "bench-parts.json"  # each part's results, kept with the document they make


def main(argv: list[str] | None = None) -> int:
    """Every part in turn. ``--reuse`` keeps the parts in docs/bench-parts.json (an interrupted bench goes
    on); ``--part NAME`` (repeatable) measures only those parts again and keeps the others."""
    ap = argparse.ArgumentParser(prog="python -m sievepack.studies.bench", description=__doc__.splitlines()[0])
    parts = {"post": lambda tmp: analyze_big(tmp),
             "cmp_small": lambda tmp: compare_plain(tmp, 1000, (1, 2, 3), ours_np=2, plain_np=1),
             "cmp_base": lambda tmp: compare_plain(tmp, 5000, (1,), ours_np=2, plain_np=2),
             "cmp_base_lammps": lambda tmp: compare_plain(tmp, 5000, (1,), ours_np=2, plain_np=2, engine="lammps"),
             "cmp_graded_lammps": lambda tmp: compare_plain(tmp, 2800, (1,), ours_np=2, plain_np=2, engine="lammps",
                                                            scene="scenes/table2-rve.toml", protocol="Table 2 x20 cell"),
             "neighbour": lambda tmp: neighbour_lists(tmp),
             "scaling": lambda tmp: slurm_scaling(tmp),
             "skins": lambda tmp: skin_sweep(tmp),
             "bins": lambda tmp: bin_sweep(tmp),
             "grow": lambda tmp: growth(tmp),
             "styles": lambda tmp: styles(tmp),
             "graded_levers": lambda tmp: graded_levers(tmp),
             "graded_step": lambda tmp: bench_graded.graded_step(tmp),
             "yade": lambda tmp: bench_yade.against_yade(tmp),
             "grow_today": lambda tmp: bench_growth.cost_against_n(tmp)}
    ap.add_argument("--reuse", action="store_true", help="keep the parts already measured")
    ap.add_argument("--part", action="append", choices=sorted(parts), help="measure only this part again")
    args = ap.parse_args(argv)
    t0 = time.perf_counter()
    done = json.loads(PARTS.read_text()) if (args.reuse or args.part) and PARTS.exists() else {}
    for name in args.part or []:
        done.pop(name, None)
    if args.part and any(name not in done for name in parts if name not in args.part):
        missing = sorted(name for name in parts if name not in done and name not in args.part)
        print(f"sievepack: error: {PARTS.relative_to(REPO)} lacks the parts {', '.join(missing)}: run `make bench` "
              "for the whole bench first", file=sys.stderr)
        return 2
    for name, part in parts.items():
        if name in done:
            continue
        t_part = time.perf_counter()
        with tempfile.TemporaryDirectory() as tmpname:
            done[name] = part(Path(tmpname))
        done.setdefault("took_s", {})[name] = time.perf_counter() - t_part
        done.setdefault("measured", {})[name] = time.strftime("%Y-%m-%d")
        PARTS.write_text(json.dumps(done, indent=1))
        print(f"bench: {name} done after {(time.perf_counter() - t0) / 60:.1f} min", file=sys.stderr)
    text = bench_doc.document(done["cmp_small"], done["cmp_base"], done["cmp_base_lammps"], done["cmp_graded_lammps"],
                    done["neighbour"], done["scaling"], done["skins"], done["bins"], done["grow"], done["post"],
                    sum(done.get("took_s", {}).values()), done.get("measured", {}),
                    {**done["styles"], "graded_levers": done["graded_levers"]} if "styles" in done else None,
                    graded_step=done.get("graded_step"), yade=done.get("yade"), grow_today=done.get("grow_today"))
    print(text)
    out = REPO / "docs" / "bench.md"
    out.write_text(text)
    print(f"written to {out.relative_to(REPO)}")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())

"""A specimen at the density asked for: `[target]` porosity, void ratio or relative density.

Two controls, both within gravitational deposition, and a third for targets beyond them:
- the deposition friction mu_dep between spheres (material.deposition_friction_deg): the spheres are
  deposited and settled with it, then the material's own friction is restored and the bed settled
  again, so the specimen ends with the scene's material. Looser with more friction: grains that
  cannot slide stop in open arches;
- the arrival of the batches (sievepack/arrival.py): gentler is looser, from a fixed drop of up to
  4 m down to a release on the bed's top.
- rolling resistance mu_r (material.rolling_friction), added at the loosest friction and arrival when
  a target is looser than those two reach, whichever of them the scene fixed: spheres roll, angular
  grains do not, and mu_r stands for that (it stays in the specimen's material).
A control the scene fixed stays fixed (controls(), rolling_free()); the reachable range then says
what the others can do.

Calibration: a small periodic cell of the same grading, material and protocol, each run once and
kept in runs/calibration/ for later runs of the same cell: the friction line (CALIBRATION_DEG) at
the scene's arrival, then, for a target beyond it and the arrival free, the friction line at the
gentlest or the hardest arrival. The bulk porosity is interpolated for the target, which is refused
(exit 2, with the reachable range) when it lies outside what the cells reached. The full scene then
runs once with the chosen controls, and the achieved bulk porosity must lie within its 95 % interval
plus target.tolerance of the target, or the run says so and exits 3, keeping the specimen.
"""
from __future__ import annotations

import hashlib
import json
import math
import os
import time
from concurrent.futures import ThreadPoolExecutor
from pathlib import Path

import numpy as np

from postproc.metrics import BLOCK_MIN_DMAX, BLOCK_MIN_DMEAN
from sievepack import arrival
from sievepack.cells import calibrated_rolling, known_limits
from sievepack.errors import SievepackError
from sievepack.plan import deck_plan
from sievepack.restart import run_or_reuse
from sievepack.runner import check_free, keep_aside, run_dir_for, run_scene
from sievepack.scene import load_scene, shown, work_dir
from sievepack.sizes import size_classes

CALIBRATION_DEG = (0.0, 20.0, 45.0)  # mu_dep of the calibration runs, degrees
CELL_MIN_DMEAN = 8.0   # the calibration cell: periodic, at least this many mean diameters wide
CELL_MIN_DMAX = 2.1    # and this many largest ones (2 is the floor for a periodic cell)
PACKED_FRACTION = 0.62  # solid fraction the cell's count is sized with


def target_porosity(scene) -> tuple[str, float, float] | None:
    """(quantity, value asked, porosity it means) of the scene's target, or None without one."""
    t = scene["target"]
    if t["porosity"] is not None:
        return "porosity", t["porosity"], t["porosity"]
    if t["void_ratio"] is not None:
        e = t["void_ratio"]
        return "void_ratio", e, e / (1 + e)
    if t["relative_density"] is not None:
        e_min, e_max = limits_of(scene)
        e = e_max - t["relative_density"] / 100 * (e_max - e_min)
        return "relative_density", t["relative_density"], e / (1 + e)
    return None


def limits_of(scene) -> tuple[float, float]:
    """e_min and e_max for a relative density: the scene's laboratory ones, else the method's own
    (`sievepack limits` of this soil)."""
    m = scene["material"]
    if m["e_min"] is not None:
        return m["e_min"], m["e_max"]
    lim = known_limits(scene)
    if lim is None:
        raise SievepackError(f"{scene.source}: target.relative_density needs material.e_min and material.e_max (the "
                             f"laboratory's limits of this soil), or `sievepack limits` run for it first")
    return lim["e_min"], lim["e_max"]


def cell_overrides(scene) -> list[str]:
    """The calibration cell: the scene's grading, material and protocol in a small periodic cell. Only the
    sizes set it, so a scene whose own arrival the impact check refuses still has one (`sievepack limits`
    chooses its arrivals itself)."""
    sizes = size_classes(scene)
    r, f = sizes.radii, sizes.number_fractions
    d_mean, d_max = float(2 * np.dot(r, f)), float(2 * r.max())
    width = max(CELL_MIN_DMEAN * d_mean, CELL_MIN_DMAX * d_max)
    mean_volume = float(np.dot(f, 4 / 3 * math.pi * r ** 3))
    # 2 d_max clear of floor and surface around a core box one uncertainty sub-block tall
    depth = 4 * d_max + max(BLOCK_MIN_DMAX * d_max, BLOCK_MIN_DMEAN * d_mean)
    n = int(math.ceil(width ** 2 * depth * PACKED_FRACTION / mean_volume))
    return ["box.sides=periodic", f"box.width={width:.6g}", f"box.depth={width:.6g}", f"particles.count={n}"]


def calibration_dir(scene_path, cell: list[str]) -> Path:
    """runs/calibration/NAME-HASH: one folder per cell and arrival, the hash of its scene without what the
    calibration varies or does not use (the name, the deposition friction, the target)."""
    scene = load_scene(scene_path, cell)
    values = {sec: dict(keys) for sec, keys in scene.values.items() if sec != "target"}
    values["scene"].pop("name", None)
    values["material"].pop("deposition_friction_deg", None)
    digest = hashlib.sha256(json.dumps(values, sort_keys=True, default=str).encode()).hexdigest()[:10]
    return work_dir() / "runs" / "calibration" / f"{scene.name}-{digest}"


ROLLING_LEVELS = (0.1, 0.3, 1.0)  # mu_r of the rolling line, added to the loosest friction and arrival
# further rolling cells, one at a time, when a full run's corrected aim lies past the line's last point (10 is the
# most material.rolling_friction allows): a target the calibration called reachable is bracketed before a miss
ROLLING_EXTENSIONS = (3.0, 10.0)


def rolling_free(scene) -> bool:
    """The third control: rolling resistance, which the calibration may add for a target looser than
    friction and arrival reach, unless the scene gives material.rolling_friction (then it stays fixed)."""
    return "material.rolling_friction" not in scene.given


def controls(scene) -> tuple[bool, bool]:
    """(friction free, arrival free): which controls the calibration may choose. A control the scene (or
    --set) fixed stays fixed: the deposition friction when material.deposition_friction_deg is given, the
    arrival when target.arrival = scene, or under auto when insertion.release, drop_height or gap is given."""
    mode = scene["target"]["arrival"]
    arrival_free = mode == "free" or (mode == "auto" and not arrival.given_by_scene(scene))
    return scene["material"]["deposition_friction_deg"] is None, arrival_free


REPLICATES_MAX = 3  # cells a calibration point may take: a cell whose interval is wider than the tolerance is
# run again on the next seeds, and the point is their mean, whose interval narrows as 1/sqrt(cells)


def replicate_mean(ms: list[dict]) -> tuple[float | None, float | None]:
    """A calibration point's porosity from its replicate cells: their mean, and its 95 % half-width (the cells'
    mean claimed half-width over sqrt(n); each cell is an independent specimen)."""
    por = [m.get("porosity_bulk") for m in ms]
    if not ms or any(x is None for x in por):
        return None, None
    unc = [m.get("porosity_bulk_uncertainty") for m in ms]
    half = None if any(u is None for u in unc) else float(np.mean(unc)) / math.sqrt(len(ms))
    return float(np.mean(por)), half


def _points(scene_path, cell: list[str], runs: list[tuple[list[str], float]], source: str,
            progress=False, tolerance: float | None = None) -> list[dict]:
    """Run (or reuse) the calibration cell at each (arrival overrides, mu_dep), two at a time on a 2-core
    machine (each is one rank), and return the points in the order asked; refused when one gave no value.
    With a ``tolerance`` (the target's), a cell whose 95 % interval is wider is replicated on the next seeds,
    up to REPLICATES_MAX cells, and the point is their mean: one noisy cell no longer sets the line."""
    def one(run):
        sets, deg = run
        home = calibration_dir(scene_path, cell + sets)
        label = f"calibration cell, mu_dep {deg:g} deg, {' '.join(sets) or 'the scene arrival'}"
        scene = load_scene(scene_path, cell + sets)
        seed = scene["insertion"]["seed"]
        ms, dirs = [], []
        for k in range(REPLICATES_MAX):
            out = home / (f"dep{deg:g}" + (f"-seed{seed + k}" if k else ""))
            more = [f"insertion.seed={seed + k}"] if k else []
            m = run_or_reuse(scene_path, cell + sets + more + [f"material.deposition_friction_deg={deg:g}"], out,
                             progress="lines" if progress else False,
                             label=label + (f", replicate {k + 1}" if k else ""), plots=False)
            ms.append(m)
            dirs.append(shown(out))
            half = replicate_mean(ms)[1]  # None while a cell claims no interval: its noise unknown, replicated too
            if tolerance is None or m.get("porosity_bulk") is None or not m.get("stable") or \
                    (half is not None and half <= tolerance):
                break
        porosity, uncertainty = replicate_mean(ms) if all(x.get("stable") for x in ms) else (None, None)
        return {"deposition_friction_deg": deg, "arrival": arrival.describe(scene), "arrival_set": sets,
                "gap": scene["insertion"]["gap"], "rolling_friction": scene["material"]["rolling_friction"],
                "porosity": porosity, "uncertainty": uncertainty, "cells": len(ms),
                "cell_porosities": [x.get("porosity_bulk") for x in ms],
                "wall_s": sum(x.get("wall_s") or 0 for x in ms),
                "stable": all(bool(x.get("stable")) for x in ms),
                "failed": next((x.get("failed") or x.get("porosity_bulk_note") for x in ms
                                if x.get("porosity_bulk") is None or not x.get("stable")), None),
                "run_dir": dirs[0], "run_dirs": dirs}
    with ThreadPoolExecutor(max_workers=max(1, min(len(runs), os.cpu_count() or 1))) as pool:
        points = list(pool.map(one, runs))
    _usable(points, source)
    return points


def _usable(points: list[dict], source: str) -> None:
    bad = [p for p in points if p["porosity"] is None or not p["stable"]]
    if bad:
        raise SievepackError(f"{source}: the calibration run at mu_dep {bad[0]['deposition_friction_deg']:g} deg "
                             f"({bad[0]['arrival']}) gave no bulk porosity ({bad[0]['failed'] or 'not stable'}; "
                             f"{bad[0]['run_dir']})")


def interpolate(points: list[dict], porosity: float, control: str) -> float | None:
    """The value of ``control`` (a point's key: deposition_friction_deg or gap) that gives the porosity,
    linear between the calibration points; None when the porosity lies outside them. Sorted by porosity,
    so a control that loosens (friction) or densifies (gap) is read alike, and a noisy point stays usable."""
    por = np.array([p["porosity"] for p in points])
    if not por.min() <= porosity <= por.max():
        return None
    order = np.argsort(por)
    return float(np.interp(porosity, por[order], np.array([p[control] for p in points], float)[order]))


def reach(points: list[dict]) -> tuple[float, float]:
    por = [p["porosity"] for p in points]
    return float(min(por)), float(max(por))


def choose(points: list[dict], porosity: float, source: str) -> tuple[float, tuple[float, float]]:
    """mu_dep for the target porosity on one arrival's friction line, and the line's reachable range.

    Refuses (SievepackError, exit 2) a target outside the range, or a calibration that gave no bulk value."""
    _usable(points, source)
    mu, (lo, hi) = interpolate(points, porosity, "deposition_friction_deg"), reach(points)
    if mu is None:
        raise SievepackError(_refusal(source, porosity, points, "deposition friction", FREE_THE_ARRIVAL))
    return mu, (lo, hi)


FREE_THE_ARRIVAL = ("; for a looser specimen release more gently (insertion.release = above_bed), for a denser one "
                    "drop from higher, or let the calibration choose the arrival (target.arrival = free)")


def _refusal(source: str, porosity: float, points: list[dict], what: str, advice: str) -> str:
    lo, hi = reach(points)
    degs = [p["deposition_friction_deg"] for p in points]
    arrivals = sorted({p["arrival"] for p in points})
    return (f"{source}: target porosity {porosity:.4f} is outside what {what} reaches with this scene's grading: "
            f"{lo:.4f}-{hi:.4f} (mu_dep {min(degs):g}-{max(degs):g} deg; {' / '.join(arrivals)}; calibration in "
            f"{Path(points[0]['run_dir']).parent.parent}){advice}")


def _same_arrival(scene_path, cell: list[str], sets: list[str]) -> bool:
    return load_scene(scene_path, cell + sets)["insertion"] == load_scene(scene_path, cell)["insertion"]


def calibrate(scene_path, overrides: list[str], scene, porosity: float, progress=False) -> dict:
    """Choose the controls for the target porosity: deposition_friction_deg and arrival_set (the overrides of
    the arrival chosen), the control interpolated and its value on its calibration line, the reachable
    range and every calibration point.

    With the friction free: its line (CALIBRATION_DEG) at the scene's arrival first; a target beyond that
    line, with the arrival free, moves to the gentlest arrival (looser) or the hardest (denser) and its
    friction line, run from the target's side and only as far as it needs. With the friction fixed: the
    arrival alone, as the above-bed gap (arrival.gap_levels)."""
    friction_free, arrival_free = controls(scene)
    cell = overrides + cell_overrides(scene)
    tol = scene["target"]["tolerance"]
    if not friction_free:
        mu = scene["material"]["deposition_friction_deg"]
        points = _points(scene_path, cell, [(_gap_set(g), mu) for g in arrival.gap_levels(scene_path, cell)],
                         scene.source, progress, tol)
        gap = interpolate(points, porosity, "gap")
        if gap is None and porosity > reach(points)[1] and rolling_free(scene):
            return _rolling_beyond(scene_path, cell, scene, porosity, points, progress)
        if gap is None:
            raise SievepackError(_refusal(scene.source, porosity, points, "the arrival (above-bed gap)",
                                         "; with material.deposition_friction_deg left out, the friction is chosen too"))
        return {"deposition_friction_deg": mu, "arrival_set": _gap_set(gap), "control": "gap", "value": gap,
                "line": points, "reachable_porosity": reach(points), "calibration": points}
    points = _points(scene_path, cell, [([], d) for d in CALIBRATION_DEG], scene.source, progress, tol)
    if not arrival_free:  # _points has refused a point without a value
        if interpolate(points, porosity, "deposition_friction_deg") is None and porosity > reach(points)[1] \
                and rolling_free(scene):
            return _rolling_beyond(scene_path, cell, scene, porosity, points, progress)
        mu, _ = choose(points, porosity, scene.source)
        return {"deposition_friction_deg": mu, "arrival_set": [], "control": "deposition_friction_deg", "value": mu,
                "line": points, "reachable_porosity": reach(points), "calibration": points}
    scene_line, line, sets = points, points, []
    if interpolate(line, porosity, "deposition_friction_deg") is None:
        sets = arrival.GENTLE if porosity > reach(line)[1] else arrival.hardest(scene_path, cell)
        if not _same_arrival(scene_path, cell, sets):
            # the two frictions on the target's side first (the most friction for a looser target, the least for
            # a denser), the third only when those two do not bracket it
            degs = sorted(CALIBRATION_DEG, reverse=porosity > reach(line)[1])
            line = _points(scene_path, cell, [(sets, d) for d in degs[:2]], scene.source, progress, tol)
            if interpolate(line, porosity, "deposition_friction_deg") is None:
                line += _points(scene_path, cell, [(sets, d) for d in degs[2:]], scene.source, progress, tol)
            line.sort(key=lambda p: p["deposition_friction_deg"])
            points = points + line
    mu = interpolate(line, porosity, "deposition_friction_deg")
    if mu is None and line is not points and reach(points)[0] <= porosity <= reach(points)[1]:
        raise SievepackError(f"{scene.source}: target porosity {porosity:.4f} falls between two arrivals' friction "
                             f"lines ({scene_line[0]['arrival']}: {reach(scene_line)[0]:.4f}-{reach(scene_line)[1]:.4f}; "
                             f"{line[0]['arrival']}: {reach(line)[0]:.4f}-{reach(line)[1]:.4f}); set an arrival "
                             f"between them in the scene (insertion.release = above_bed with a gap, or a lower "
                             f"drop_height) and run again")
    if mu is None and porosity > reach(points)[1] and rolling_free(scene):
        return _rolling_beyond(scene_path, cell, scene, porosity, points, progress)
    if mu is None:
        raise SievepackError(_refusal(scene.source, porosity, points, "deposition friction and the arrival",
                                      "; no arrival the impact check accepts reaches it with mu_dep 0-45 deg"))
    return {"deposition_friction_deg": mu, "arrival_set": list(sets), "control": "deposition_friction_deg", "value": mu,
            "line": line, "reachable_porosity": reach(points), "calibration": points}


def _rolling_beyond(scene_path, cell: list[str], scene, porosity: float, points: list[dict], progress) -> dict:
    """Rolling resistance at the loosest point the other controls reached, whichever of them the scene fixed."""
    return rolling_line(scene_path, cell, scene, porosity, points, loosest=max(points, key=lambda p: p["porosity"]),
                        progress=progress)


def rolling_line(scene_path, cell: list[str], scene, porosity: float, points: list[dict], loosest: dict,
                 progress=False) -> dict:
    """The third control, for a target looser than friction and arrival reach: rolling resistance mu_r
    (ROLLING_LEVELS) added at the loosest calibration point's friction and arrival, read off the line it
    makes from mu_r 0 (that point) up. The specimen keeps the mu_r chosen: it stands for grain shape, a
    property of the material, where the deposition friction is restored after deposition."""
    base, deg = list(loosest["arrival_set"]), loosest["deposition_friction_deg"]
    line = [loosest]
    # one at a time: most targets need only the first one or two; the extensions before a refusal, as after a miss
    for level in ROLLING_LEVELS + ROLLING_EXTENSIONS:
        line += _points(scene_path, cell, [(base + [f"material.rolling_friction={level:g}"], deg)], scene.source, progress,
                        scene["target"]["tolerance"])
        if interpolate(line, porosity, "rolling_friction") is not None:
            break
    points = points + line[1:]
    mu_r = interpolate(line, porosity, "rolling_friction")
    if mu_r is None:
        raise SievepackError(_refusal(scene.source, porosity, points, "deposition friction, the arrival and rolling "
                                      "resistance", f"; even mu_r {ROLLING_EXTENSIONS[-1]:g}, the most "
                                      "material.rolling_friction allows, does not make it this loose"))
    return {"deposition_friction_deg": deg, "arrival_set": base + [f"material.rolling_friction={mu_r:.4g}"],
            "base_set": base, "control": "rolling_friction", "value": mu_r, "line": line,
            "reachable_porosity": reach(points), "calibration": points}


def next_extension(line: list[dict], aim_cell: float) -> float | None:
    """The next rolling level (ROLLING_EXTENSIONS) to add when a corrected aim lies looser than the rolling line
    reaches; None when the aim lies on the line or every level has been run."""
    if aim_cell <= max(p["porosity"] for p in line):
        return None
    top = max(p["rolling_friction"] for p in line)
    return next((level for level in ROLLING_EXTENSIONS if level > top), None)


def extend_rolling(scene_path, overrides: list[str], scene, chosen: dict, aim_cell: float, progress=False):
    """The rolling line with cells at ROLLING_EXTENSIONS added, one at a time until one brackets the corrected
    aim, and the control's value for it; None when even mu_r 10 does not reach the aim (the miss then stands)."""
    if chosen["control"] != "rolling_friction" or next_extension(chosen["line"], aim_cell) is None:
        return None
    cell = overrides + cell_overrides(scene)
    line, calibration = list(chosen["line"]), list(chosen["calibration"])
    while (level := next_extension(line, aim_cell)) is not None:
        more = _points(scene_path, cell, [(chosen["base_set"] + [f"material.rolling_friction={level:g}"],
                                           chosen["deposition_friction_deg"])], scene.source, progress,
                       scene["target"]["tolerance"])
        line, calibration = line + more, calibration + more
    value = interpolate(line, aim_cell, "rolling_friction")
    if value is None:
        return None
    return {**chosen, "line": line, "calibration": calibration, "reachable_porosity": reach(calibration)}, value


def back_off_rolling(chosen: dict, aim_cell: float):
    """A corrected aim denser than the rolling line's mu_r 0 point: rolling resistance off again, and the friction
    line at the same arrival read instead (the calibration ran it first), with the control's value for the aim;
    None when the control is not rolling resistance or the friction line does not reach the aim either."""
    if chosen["control"] != "rolling_friction" or aim_cell >= min(p["porosity"] for p in chosen["line"]):
        return None
    line = sorted((p for p in chosen["calibration"] if not p["rolling_friction"]
                   and p["arrival_set"] == chosen["base_set"]), key=lambda p: p["deposition_friction_deg"])
    value = interpolate(line, aim_cell, "deposition_friction_deg") if len(line) >= 2 else None
    if value is None:
        return None
    return {**chosen, "control": "deposition_friction_deg", "line": line, "arrival_set": list(chosen["base_set"])}, value


def why_missed(chosen: dict, aim_cell: float, scene) -> str:
    """Why a further attempt cannot aim at the target, and what would reach it."""
    lo, hi = reach(chosen["line"])
    looser = aim_cell > hi
    if looser and chosen["control"] == "rolling_friction":
        what = "even rolling resistance mu_r 10, the most material.rolling_friction allows, does not make it this loose"
    elif looser:
        what = ("a looser specimen needs a gentler arrival or rolling resistance"
                + ("" if rolling_free(scene) else " (the scene fixes material.rolling_friction)"))
    else:
        what = ("a denser specimen needs a harder arrival (target.arrival = free, or a higher insertion.drop_height) "
                "or less deposition friction than the calibration's least")
    return (f"the full scene reads {'looser' if not looser else 'denser'} than its calibration cell, and the aim "
            f"corrected by that offset ({aim_cell:.4f} on the cell) lies outside the cell's reach on this control "
            f"({lo:.4f}-{hi:.4f}): {what}")


def _say_why(result: dict, why: str) -> dict:
    """A missed target's problem, with why no further attempt was made, in the result, metrics.json and report.md."""
    t = result.get("target") or {}
    old = t.get("problem")
    if not old:
        return result
    t["problem"] = f"{old}; no further attempt: {why}"
    run_dir = Path(result["run_dir"])
    metrics = run_dir / "metrics.json"
    if metrics.exists():
        m = json.loads(metrics.read_text())
        m.setdefault("target", {})["problem"] = t["problem"]
        metrics.write_text(json.dumps(m, indent=1))
    report = run_dir / "report.md"
    if report.exists():
        report.write_text(report.read_text().replace(old, t["problem"]))
    return result


def _gap_set(gap: float) -> list[str]:
    return ["insertion.release=above_bed", f"insertion.gap={gap:.4g}"]


def cell_porosity(line: list[dict], control: str, value: float) -> float:
    """What the calibration cell gives at this value of the control, linear between its points."""
    order = np.argsort([p[control] for p in line])
    return float(np.interp(value, np.array([p[control] for p in line], float)[order],
                           np.array([p["porosity"] for p in line])[order]))


def corrected_aim(line: list[dict], control: str, aim_cell: float, achieved: float, predicted: float):
    """The next aim on the calibration line after a full run that missed, and the control's value for it (None
    beyond the line). The full scene and the small cell differ (depth, walls, the bed's layering near its
    floor), so the cell's porosity at a control is off by an offset, measured by the run that missed."""
    aim_cell -= achieved - predicted
    return aim_cell, interpolate(line, aim_cell, control)


def secant(x0: float, n0: float, x1: float, n1: float, porosity: float, line: list[dict], control: str):
    """The control's value for the target porosity on the line through two full runs (x0, n0) and (x1, n1),
    kept within the calibrated range of the control; None when the two runs read the same porosity."""
    if n1 == n0:
        return None
    x = x1 + (porosity - n1) * (x1 - x0) / (n1 - n0)
    values = [p[control] for p in line]
    return float(min(max(x, min(values)), max(values)))


def run_targeted(scene_path=None, overrides: list[str] | None = None, **run_options) -> dict:
    """Calibrate, run the scene once with the chosen controls, and judge the achieved density; metrics.json's
    `target` section says all of it. A missed target is ``stable`` with ``target.met`` false."""
    overrides = list(overrides or [])
    scene = load_scene(scene_path, overrides)
    lab_rolling = calibrated_rolling(scene)
    if lab_rolling:  # `sievepack limits --match-lab` chose the mu_r that makes this soil's e_max the lab's
        overrides.append(f"material.rolling_friction={lab_rolling['rolling_friction']:.4g}")
        scene = load_scene(scene_path, overrides)
    aim = target_porosity(scene)
    if aim is None:
        raise SievepackError(f"{scene.source}: no [target] (porosity, void_ratio or relative_density)")
    quantity, value, porosity = aim
    friction_free, arrival_free = controls(scene)
    if not (friction_free or arrival_free):
        fixed_by = ", ".join(arrival.given_by_scene(scene)) if scene["target"]["arrival"] == "auto" else "target.arrival = scene"
        raise SievepackError(f"{scene.source}: target.{quantity} needs a control to choose, and the scene fixes both: "
                             f"material.deposition_friction_deg and the arrival ({fixed_by}); leave one free "
                             f"(target.arrival = free lets the calibration change the arrival)")
    plan = deck_plan(scene)
    d_max = 2 * max(plan["sizes"]["radii"])
    if plan["bed_height_estimate"] < 5 * d_max:  # 2 d_max clear of floor and surface, and a core between
        raise SievepackError(f"{scene.source}: a target is a bulk (core-box) density, and this bed (about "
                             f"{plan['bed_height_estimate'] / d_max:.2g} d_max deep) is too thin for a core box; "
                             f"raise particles.count")
    run_dir = run_dir_for(scene, run_options.pop("out", None))
    check_free(run_dir, run_options.get("force", False))  # before the calibration, not after it
    t0 = time.perf_counter()
    chosen = calibrate(scene_path, overrides, scene, porosity, progress=run_options.get("progress", True))
    e_min, e_max = limits_of(scene) if quantity == "relative_density" else (None, None)
    asked = {"quantity": quantity, "value": value, "porosity": porosity, "tolerance": scene["target"]["tolerance"],
             "e_min": e_min, "e_max": e_max,
             "controls": [c for c, free in (("deposition friction", friction_free), ("arrival", arrival_free)) if free]
                         + (["rolling resistance"] if chosen["control"] == "rolling_friction" else []),
             "reachable_porosity": list(chosen["reachable_porosity"]), "calibration": chosen["calibration"],
             "lab_matched_rolling": None if not lab_rolling else {
                 "rolling_friction": lab_rolling["rolling_friction"], "source": lab_rolling["source"],
                 "method_e_min": lab_rolling["method"]["e_min"], "method_e_max": lab_rolling["method"]["e_max"]},
             "calibration_s": time.perf_counter() - t0}
    attempts, aim_cell = [], porosity
    for k in range(1, scene["target"]["attempts"] + 1):
        final = overrides + chosen["arrival_set"] + [f"material.deposition_friction_deg={chosen['deposition_friction_deg']:.4g}"]
        request = {**asked, "deposition_friction_deg": chosen["deposition_friction_deg"],
                   "arrival": arrival.describe(load_scene(scene_path, final)), "arrival_set": chosen["arrival_set"],
                   "cell_porosity": cell_porosity(chosen["line"], chosen["control"], chosen["value"]),
                   "rolling_friction": load_scene(scene_path, final)["material"]["rolling_friction"],
                   "attempt": k, "earlier_attempts": list(attempts)}
        result = run_scene(scene_path, final, out=run_dir, extra={"target": request}, **run_options)
        t = result["target"]
        # a further attempt aims within the tolerance itself: the interval of a coarse grading's core box can be
        # wide enough (0.015 on Table 2) to call a specimen met that is 0.015 off
        if t.get("on_target") or not result["stable"] or t.get("achieved_porosity") is None \
                or k == scene["target"]["attempts"]:
            return result
        # this attempt as it ran, taken before a back-off below changes the control
        ran = {"control": chosen["control"], "deposition_friction_deg": chosen["deposition_friction_deg"],
               "gap": chosen["value"] if chosen["control"] == "gap" else None,
               "rolling_friction": request["rolling_friction"], "arrival_set": chosen["arrival_set"],
               "cell_porosity": request["cell_porosity"], "achieved_porosity": t["achieved_porosity"],
               "uncertainty": t["uncertainty"], "wall_s": result.get("wall_s")}
        aim_cell, corrected = corrected_aim(chosen["line"], chosen["control"], aim_cell, t["achieved_porosity"],
                                            request["cell_porosity"])
        # two full runs on one control now: the full scene's own slope, between them, replaces the cell's
        if attempts and attempts[-1]["control"] == chosen["control"]:
            corrected = secant(attempts[-1][chosen["control"]], attempts[-1]["achieved_porosity"], chosen["value"],
                               t["achieved_porosity"], porosity, chosen["line"], chosen["control"])
        if corrected is None:  # beyond the calibrated line: a rolling line is extended by one cell first
            extended = extend_rolling(scene_path, overrides, scene, chosen, aim_cell,
                                      progress=run_options.get("progress", True)) or back_off_rolling(chosen, aim_cell)
            if extended is None:  # the corrected aim lies beyond what the controls reach: the miss stands (exit 3)
                return _say_why(result, why_missed(chosen, aim_cell, scene))
            chosen, corrected = extended
            asked["calibration"], asked["reachable_porosity"] = chosen["calibration"], list(chosen["reachable_porosity"])
        kept = keep_aside(run_dir, f"attempt-{k}")
        attempts.append({"run_dir": str(kept), **ran})
        chosen = {**chosen, "value": corrected}
        if chosen["control"] == "gap":
            chosen["arrival_set"] = _gap_set(corrected)
        elif chosen["control"] == "rolling_friction":
            chosen["arrival_set"] = chosen["base_set"] + [f"material.rolling_friction={corrected:.4g}"]
        else:
            chosen["deposition_friction_deg"] = corrected
    return result

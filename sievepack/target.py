"""A specimen at the density asked for: `[target]` porosity, void ratio or relative density.

The control is the deposition friction mu_dep between spheres (material.deposition_friction_deg):
the spheres are deposited and settled with it, then the material's own friction is restored and
the bed settled again, so the specimen ends with the scene's material. Looser with more friction:
grains that cannot slide stop in open arches. The arrival (drop height or release) stays the
scene's, and bounds what friction alone can reach.

Calibration: a small periodic cell of the same grading, material and protocol (CALIBRATION_DEG),
each run once and kept in runs/calibration/ for later runs of the same cell; the bulk porosity
against mu_dep is interpolated for the target, which is refused (exit 2, with the reachable range)
when it lies outside what the cell reached. The full scene then runs once with the chosen mu_dep,
and the achieved bulk porosity must lie within its 95 % interval plus target.tolerance of the
target, or the run says so and exits 3, keeping the specimen.
"""
from __future__ import annotations

import hashlib
import json
import math
import time
from pathlib import Path

import numpy as np

from postproc.metrics import BLOCK_MIN_DMAX, BLOCK_MIN_DMEAN
from sievepack.cells import known_limits
from sievepack.errors import SievepackError
from sievepack.plan import deck_plan
from sievepack.runner import run_scene
from sievepack.scene import REPO, load_scene
from sievepack.study import run_or_reuse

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
    """The calibration cell: the scene's grading, material and protocol in a small periodic cell."""
    plan = deck_plan(scene)
    r = np.array(plan["sizes"]["radii"])
    f = np.array(plan["sizes"]["number_fractions"])
    d_mean, d_max = float(2 * np.dot(r, f)), float(2 * r.max())
    width = max(CELL_MIN_DMEAN * d_mean, CELL_MIN_DMAX * d_max)
    mean_volume = float(np.dot(f, 4 / 3 * math.pi * r ** 3))
    # 2 d_max clear of floor and surface around a core box one uncertainty sub-block tall
    depth = 4 * d_max + max(BLOCK_MIN_DMAX * d_max, BLOCK_MIN_DMEAN * d_mean)
    n = int(math.ceil(width ** 2 * depth * PACKED_FRACTION / mean_volume))
    return ["box.sides=periodic", f"box.width={width:.6g}", f"box.depth={width:.6g}", f"particles.count={n}"]


def calibration_dir(scene_path, cell: list[str]) -> Path:
    """runs/calibration/NAME-HASH: one folder per cell, the hash of its scene without what the calibration
    varies or does not use (the name, the deposition friction, the target)."""
    scene = load_scene(scene_path, cell)
    values = {sec: dict(keys) for sec, keys in scene.values.items() if sec != "target"}
    values["scene"].pop("name", None)
    values["material"].pop("deposition_friction_deg", None)
    digest = hashlib.sha256(json.dumps(values, sort_keys=True, default=str).encode()).hexdigest()[:10]
    return REPO / "runs" / "calibration" / f"{scene.name}-{digest}"


def calibrate(scene_path, overrides: list[str], scene) -> list[dict]:
    """The calibration points: bulk porosity (with its interval) and cost at each CALIBRATION_DEG."""
    cell = overrides + cell_overrides(scene)
    where = calibration_dir(scene_path, cell)
    points = []
    for deg in CALIBRATION_DEG:
        out = where / f"dep{deg:g}"
        m = run_or_reuse(scene_path, cell + [f"material.deposition_friction_deg={deg:g}"], out)
        points.append({"deposition_friction_deg": deg, "porosity": m.get("porosity_bulk"),
                       "uncertainty": m.get("porosity_bulk_uncertainty"), "wall_s": m.get("wall_s"),
                       "stable": bool(m.get("stable")), "failed": m.get("failed") or m.get("porosity_bulk_note"),
                       "run_dir": str(out.relative_to(REPO)) if out.is_relative_to(REPO) else str(out)})
    return points


def choose(points: list[dict], porosity: float, source: str) -> tuple[float, tuple[float, float]]:
    """mu_dep for the target porosity by interpolation between the calibration points, and the reachable range.

    Refuses (SievepackError, exit 2) a target outside the range, or a calibration that gave no bulk value."""
    bad = [p for p in points if p["porosity"] is None or not p["stable"]]
    if bad:
        raise SievepackError(f"{source}: the calibration run at mu_dep {bad[0]['deposition_friction_deg']:g} deg gave "
                             f"no bulk porosity ({bad[0]['failed'] or 'not stable'}; {bad[0]['run_dir']})")
    deg = np.array([p["deposition_friction_deg"] for p in points])
    por = np.array([p["porosity"] for p in points])
    lo, hi = float(por.min()), float(por.max())
    if not lo <= porosity <= hi:
        raise SievepackError(
            f"{source}: target porosity {porosity:.4f} is outside what deposition friction reaches with this "
            f"scene's grading and release: {lo:.4f}-{hi:.4f} (mu_dep {deg.min():g}-{deg.max():g} deg, calibration in "
            f"{Path(points[0]['run_dir']).parent}); for a looser specimen release more gently "
            f"(insertion.release = above_bed), for a denser one drop from higher")
    order = np.argsort(por)  # porosity rises with friction; sorting keeps a noisy calibration usable
    return float(np.interp(porosity, por[order], deg[order])), (lo, hi)


def run_targeted(scene_path=None, overrides: list[str] | None = None, **run_options) -> dict:
    """Calibrate, run the scene once at the chosen mu_dep, and judge the achieved density; metrics.json's
    `target` section says all of it. A missed target is ``stable`` with ``target.met`` false."""
    overrides = list(overrides or [])
    scene = load_scene(scene_path, overrides)
    aim = target_porosity(scene)
    if aim is None:
        raise SievepackError(f"{scene.source}: no [target] (porosity, void_ratio or relative_density)")
    if scene["material"]["deposition_friction_deg"] is not None:
        raise SievepackError(f"{scene.source}: target.{aim[0]} chooses material.deposition_friction_deg itself; "
                             f"give one or the other")
    quantity, value, porosity = aim
    plan = deck_plan(scene)
    d_max = 2 * max(plan["sizes"]["radii"])
    if plan["bed_height_estimate"] < 5 * d_max:  # 2 d_max clear of floor and surface, and a core between
        raise SievepackError(f"{scene.source}: a target is a bulk (core-box) density, and this bed (about "
                             f"{plan['bed_height_estimate'] / d_max:.2g} d_max deep) is too thin for a core box; "
                             f"raise particles.count")
    t0 = time.perf_counter()
    points = calibrate(scene_path, overrides, scene)
    spent = time.perf_counter() - t0
    mu, reach = choose(points, porosity, scene.source)
    e_min, e_max = limits_of(scene) if quantity == "relative_density" else (None, None)
    request = {"quantity": quantity, "value": value, "porosity": porosity, "tolerance": scene["target"]["tolerance"],
               "e_min": e_min, "e_max": e_max, "deposition_friction_deg": mu,
               "reachable_porosity": list(reach), "calibration": points, "calibration_s": spent,
               "control": "deposition friction between spheres; the arrival (drop height, release) is the scene's"}
    return run_scene(scene_path, overrides + [f"material.deposition_friction_deg={mu:.4g}"],
                     extra={"target": request}, **run_options)

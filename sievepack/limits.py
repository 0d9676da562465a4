"""`sievepack limits SCENE_OR_TABLE`: the densest and loosest packings of a soil this method makes.

Both are deposited on the small periodic cell of `[target]`'s calibration (sievepack/target.py):
densest with no friction between spheres while they fall and settle (mu_dep 0) and the hardest
arrival the impact check allows (arrival.hardest: the fixed release from the highest drop it accepts,
up to 4 m, else the widest above-bed gap it accepts); loosest with mu_dep LOOSE_FRICTION_DEG and the
gentlest arrival (arrival.GENTLE: released on the bed, no gap).
The material's own friction is restored in both before the final settling. e_min and e_max are
the void ratios of their core boxes, with the 95 % half-width of each. Where the scene gives no
rolling resistance, both cells run again with mu_r ROLLING_MU_R: the limits with rolling resistance.
`--match-lab` (lab_match) chooses the mu_r whose loosest packing meets the laboratory's e_max.

These are this method's limits, not the laboratory's: ASTM D4253 (vibratory table) and D4254
(funnel deposition) are other procedures on the real grains, and a frictionless DEM deposition
of mono-sized spheres partly crystallises, which no sand does. The results are kept in
runs/limits/DIGEST/limits.json (cells.limits_file), where a later run of the same soil finds them
and gives its D_r against them when the scene has no material.e_min and e_max of its own.
"""
from __future__ import annotations

import json
import sys
import time
from concurrent.futures import ThreadPoolExecutor

import numpy as np

from sievepack import arrival
from sievepack.cells import lab_match_file, limits_file, write_atomically
from sievepack.errors import SievepackError
from sievepack.plan import THROUGHPUT_GUESS, deck_plan, plan_cost
from sievepack.scene import load_scene, shown
from sievepack.restart import run_or_reuse
from sievepack.target import cell_overrides

DENSE_FRICTION_DEG = 0.0
LOOSE_FRICTION_DEG = 60.0
ROLLING_MU_R = 1.0  # the limits "with rolling resistance": mu_r of both cells, where the scene gives none
MATCH_LEVELS = (0.1, 0.3, 1.0, 3.0)  # mu_r of the loose cells --match-lab tries, in turn, until they bracket e_max


def _settings(scene_path, cell: list[str], mu_r: float | None = None) -> dict[str, list[str]]:
    dense = arrival.hardest(scene_path, cell)
    roll = [] if mu_r is None else [f"material.rolling_friction={mu_r:.4g}"]
    return {"dense": cell + dense + [f"material.deposition_friction_deg={DENSE_FRICTION_DEG:g}"] + roll,
            "loose": cell + arrival.GENTLE + [f"material.deposition_friction_deg={LOOSE_FRICTION_DEG:g}"] + roll}


def measure(scene_path=None, overrides: list[str] | None = None, match_lab: bool = False, progress: bool = True) -> dict:
    """Run (or reuse) the densest and loosest cells of the scene's soil, and, where the scene gives no
    rolling resistance, the same two with mu_r ROLLING_MU_R; write and return limits.json. ``match_lab``:
    also choose the mu_r whose loosest packing meets the scene's laboratory e_max (lab_match)."""
    overrides = list(overrides or [])
    scene = load_scene(scene_path, overrides)
    if match_lab and scene["material"]["e_min"] is None:
        raise SievepackError(f"{scene.source}: --match-lab needs the laboratory's limits, material.e_min and "
                             f"material.e_max (ASTM D4253/D4254), in the scene or with --set")
    if match_lab and "material.rolling_friction" in scene.given:
        raise SievepackError(f"{scene.source}: --match-lab chooses material.rolling_friction, and the scene gives it; "
                             f"drop it from the scene")
    cell = overrides + cell_overrides(scene)
    out = limits_file(scene)
    settings = _settings(scene_path, cell)
    with_rolling = "material.rolling_friction" not in scene.given
    if with_rolling:
        settings.update({f"{k}-rolling": v for k, v in _settings(scene_path, cell, ROLLING_MU_R).items()})
    dense_arrival = (f"{arrival.describe(load_scene(scene_path, cell + arrival.hardest(scene_path, cell)))}, the "
                     f"hardest the impact check "
                     f"accepts (up to {arrival.DROP_MAX_M:g} m)")
    result = {"source": scene.source, "cell": cell_overrides(scene), "runs": {}}
    guess = max(plan_cost(deck_plan(load_scene(scene_path, sets))) for sets in settings.values()) / THROUGHPUT_GUESS
    rounds = (len(settings) + 1) // 2
    print(f"sievepack: {scene.source}: {len(settings)} cells of {load_scene(scene_path, cell)['particles']['count']} "
          f"spheres, two at a time, one rank each: about {_duration(rounds * guess)} unless kept from before "
          f"({out.parent})" + (", then the cells --match-lab needs" if match_lab else ""), file=sys.stderr)

    def one(item):
        name, sets = item
        t0 = time.perf_counter()
        shown = "lines" if progress else False
        return name, run_or_reuse(scene_path, sets, out.parent / name, progress=shown, label=f"{name} cell",
                                  plots=False), \
            time.perf_counter() - t0

    with ThreadPoolExecutor(max_workers=2) as pool:
        done = list(pool.map(one, settings.items()))
    for name, m, spent in done:
        mu_r = ROLLING_MU_R if name.endswith("-rolling") else scene["material"]["rolling_friction"]
        result["runs"][name] = _run_record(scene, name, m, spent, out.parent / name, dense_arrival, mu_r)
    result["e_min"], result["e_max"] = result["runs"]["dense"]["void_ratio"], result["runs"]["loose"]["void_ratio"]
    result["rolling_friction"] = scene["material"]["rolling_friction"]
    if with_rolling:
        result["with_rolling"] = {"rolling_friction": ROLLING_MU_R, "e_min": result["runs"]["dense-rolling"]["void_ratio"],
                                  "e_max": result["runs"]["loose-rolling"]["void_ratio"]}
    result["note"] = ("the density limits of this DEM method (deposition friction and arrival, on a small periodic "
                      "cell), not the ASTM D4253/D4254 laboratory limits")
    if match_lab:
        result["lab_match"] = lab_match(scene_path, scene, cell, out, result["runs"]["loose"], dense_arrival, progress)
    out.parent.mkdir(parents=True, exist_ok=True)
    write_atomically(out, json.dumps(result, indent=2))
    if match_lab:
        write_atomically(lab_match_file(scene), json.dumps(result["lab_match"], indent=2))
    return result


def _duration(seconds: float) -> str:
    return f"{seconds:.0f} s" if seconds < 90 else f"{seconds / 60:.0f} min"


def _run_record(scene, name: str, m: dict, spent: float, run_dir, dense_arrival: str, mu_r: float) -> dict:
    n, dn = m.get("porosity_bulk"), m.get("porosity_bulk_uncertainty")
    if n is None:
        raise SievepackError(f"{scene.source}: the {name} cell gave no bulk porosity "
                             f"({m.get('failed') or m.get('porosity_bulk_note')}; {run_dir})")
    dense = name.startswith("dense")
    return {"porosity": n, "porosity_uncertainty": dn, "void_ratio": n / (1 - n),
            "void_ratio_uncertainty": None if dn is None else dn / (1 - n) ** 2,
            "solid_fraction_core": (m.get("order") or {}).get("solid_fraction_core"),
            "deposition_friction_deg": DENSE_FRICTION_DEG if dense else LOOSE_FRICTION_DEG,
            "rolling_friction": mu_r,
            "arrival": dense_arrival if dense else "released on the bed, no gap",
            "wall_s": m.get("wall_s"), "this_call_s": spent, "n": m.get("n_particles"),
            "run_dir": shown(run_dir)}


def lab_match(scene_path, scene, cell: list[str], out, loose: dict, dense_arrival: str, progress: bool = True) -> dict:
    """mu_r for which the loosest cell (mu_dep LOOSE_FRICTION_DEG, released on the bed) meets the laboratory
    e_max: loose cells at MATCH_LEVELS in turn until two bracket it, mu_r interpolated in void ratio, then
    both cells run at that mu_r: the e_max it gives (against the lab's) and the e_min (against the lab's)."""
    e_min_lab, e_max_lab = scene["material"]["e_min"], scene["material"]["e_max"]
    line = [(0.0, loose["void_ratio"])]
    for level in MATCH_LEVELS:
        if line[-1][1] >= e_max_lab:
            break
        sets = _settings(scene_path, cell, level)["loose"]
        m = run_or_reuse(scene_path, sets, out.parent / f"loose-mu_r{level:g}", progress="lines" if progress else False,
                         label=f"loose cell, mu_r {level:g}", plots=False)
        line.append((level, _run_record(scene, f"loose at mu_r {level:g}", m, 0.0, out.parent / f"loose-mu_r{level:g}",
                                        dense_arrival, level)["void_ratio"]))
    if not line[0][1] <= e_max_lab <= line[-1][1]:
        raise SievepackError(f"{scene.source}: the laboratory e_max {e_max_lab:g} is outside what rolling resistance "
                             f"reaches on this soil's loosest packing: e {line[0][1]:.3f} (mu_r 0) to {line[-1][1]:.3f} "
                             f"(mu_r {line[-1][0]:g}); check material.e_max")
    mu = [p[0] for p in line]
    e = [p[1] for p in line]
    order = sorted(range(len(e)), key=lambda i: e[i])
    mu_r = float(np.interp(e_max_lab, [e[i] for i in order], [mu[i] for i in order]))
    settings = _settings(scene_path, cell, mu_r)
    runs = {}

    def matched(kv):
        return run_or_reuse(scene_path, kv[1], out.parent / f"{kv[0]}-matched", progress="lines" if progress else False,
                            label=f"{kv[0]} cell at mu_r {mu_r:.3g}", plots=False)
    with ThreadPoolExecutor(max_workers=2) as pool:
        for name, m in zip(settings, pool.map(matched, settings.items())):
            runs[name] = _run_record(scene, name, m, 0.0, out.parent / f"{name}-matched", dense_arrival, mu_r)
    return {"rolling_friction": mu_r, "lab": {"e_min": e_min_lab, "e_max": e_max_lab},
            "method": {"e_min": runs["dense"]["void_ratio"], "e_max": runs["loose"]["void_ratio"]},
            "line": [{"rolling_friction": a, "e_max": b} for a, b in line], "runs": runs,
            "note": ("rolling resistance chosen so that this method's loosest packing has the laboratory's e_max: it "
                     "mimics the interlocking of angular grains on packing; it is not grain shape for shearing "
                     "without a check of its own (a triaxial or direct-shear test against the lab)")}

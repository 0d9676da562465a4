"""`sievepack limits SCENE_OR_TABLE`: the densest and loosest packings of a soil this method makes.

Both are deposited on the small periodic cell of `[target]`'s calibration (sievepack/target.py):
densest with no friction between spheres while they fall and settle (mu_dep 0) and the hardest
arrival the impact check allows (arrival.hardest: the fixed release from the highest drop it accepts,
up to 4 m, else the widest above-bed gap it accepts); loosest with mu_dep LOOSE_FRICTION_DEG and the
gentlest arrival (arrival.GENTLE: released on the bed, no gap).
The material's own friction is restored in both before the final settling. e_min and e_max are
the void ratios of their core boxes, with the 95 % half-width of each.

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

from sievepack import arrival
from sievepack.cells import limits_file
from sievepack.errors import SievepackError
from sievepack.plan import THROUGHPUT_GUESS, deck_plan, plan_cost
from sievepack.scene import REPO, load_scene
from sievepack.runner import run_or_reuse
from sievepack.target import cell_overrides

DENSE_FRICTION_DEG = 0.0
LOOSE_FRICTION_DEG = 60.0


def measure(scene_path=None, overrides: list[str] | None = None) -> dict:
    """Run (or reuse) the densest and loosest cells of the scene's soil; write and return limits.json."""
    overrides = list(overrides or [])
    scene = load_scene(scene_path, overrides)
    cell = overrides + cell_overrides(scene)
    out = limits_file(scene)
    dense = arrival.hardest(scene_path, cell)
    settings = {"dense": cell + dense + [f"material.deposition_friction_deg={DENSE_FRICTION_DEG:g}"],
                "loose": cell + arrival.GENTLE + [f"material.deposition_friction_deg={LOOSE_FRICTION_DEG:g}"]}
    dense_arrival = (f"{arrival.describe(load_scene(scene_path, cell + dense))}, the hardest the impact check "
                     f"accepts (up to {arrival.DROP_MAX_M:g} m)")
    result = {"source": scene.source, "cell": cell_overrides(scene), "runs": {}}
    guess = max(plan_cost(deck_plan(load_scene(scene_path, sets))) for sets in settings.values()) / THROUGHPUT_GUESS
    print(f"sievepack: {scene.source}: two cells of {load_scene(scene_path, cell)['particles']['count']} spheres, "
          f"side by side, one rank each: about {guess / 60:.0f} min unless kept from before ({out.parent})",
          file=sys.stderr)

    def one(item):
        name, sets = item
        t0 = time.perf_counter()
        return name, run_or_reuse(scene_path, sets, out.parent / name), time.perf_counter() - t0

    with ThreadPoolExecutor(max_workers=2) as pool:
        done = list(pool.map(one, settings.items()))
    for name, m, spent in done:
        n, dn = m.get("porosity_bulk"), m.get("porosity_bulk_uncertainty")
        if n is None:
            raise SievepackError(f"{scene.source}: the {name} cell gave no bulk porosity "
                                 f"({m.get('failed') or m.get('porosity_bulk_note')}; {out.parent / name})")
        result["runs"][name] = {
            "porosity": n, "porosity_uncertainty": dn, "void_ratio": n / (1 - n),
            "void_ratio_uncertainty": None if dn is None else dn / (1 - n) ** 2,
            "solid_fraction_core": (m.get("order") or {}).get("solid_fraction_core"),
            "deposition_friction_deg": DENSE_FRICTION_DEG if name == "dense" else LOOSE_FRICTION_DEG,
            "arrival": dense_arrival if name == "dense" else "released on the bed, no gap",
            "wall_s": m.get("wall_s"), "this_call_s": spent, "n": m.get("n_particles"),
            "run_dir": str((out.parent / name).relative_to(REPO)) if out.is_relative_to(REPO) else str(out.parent / name)}
    result["e_min"], result["e_max"] = result["runs"]["dense"]["void_ratio"], result["runs"]["loose"]["void_ratio"]
    result["note"] = ("the density limits of this DEM method (deposition friction and arrival, on a small periodic "
                      "cell), not the ASTM D4253/D4254 laboratory limits")
    out.parent.mkdir(parents=True, exist_ok=True)
    out.write_text(json.dumps(result, indent=2))
    return result

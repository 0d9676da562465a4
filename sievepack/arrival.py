"""How the batches arrive on the bed: the second control of a specimen's density, after the friction
between spheres while they are deposited.

A harder arrival packs denser: a sphere landing fast knocks its neighbours into the gaps below it. The
arrivals the density controls use, each a list of --set overrides on a scene:

- gentlest (GENTLE): released on the bed's top, no gap (insertion.release = above_bed, gap 0);
- the scene's own (no overrides);
- hardest (hardest()): the fixed release from the highest drop, up to DROP_MAX_M, that the scene's impact
  and batch checks accept; where they accept no fixed drop, above the bed with the widest gap they accept.

Between the two ends the arrival is continuous in the above-bed gap (gap_levels()), which is how a
target is reached with the friction held fixed. Only the impact check bounds the hard end: an arrival
it refuses would squeeze a sphere past what the linear law can represent.
"""
from __future__ import annotations

from sievepack.errors import SievepackError
from sievepack.plan import deck_plan
from sievepack.scene import load_scene

GENTLE = ["insertion.release=above_bed", "insertion.gap=0"]
DROP_MAX_M = 4.0  # the paper's base drop; a higher one packs no denser in its N study's beds
BISECT_STEPS = 12  # for the highest drop or the widest gap the checks accept
ARRIVAL_KEYS = ("release", "drop_height", "gap")  # the insertion keys that say how batches arrive


def accepted(scene_path, overrides: list[str]) -> bool:
    """Whether the scene with these overrides passes its plan's checks (impact, batches, geometry)."""
    try:
        deck_plan(load_scene(scene_path, overrides))
        return True
    except SievepackError:
        return False


def _highest(scene_path, base: list[str], key: str, hi: float) -> float | None:
    """The largest value of insertion.KEY in (0, hi] the checks accept with ``base``, by bisection; None if none."""
    if accepted(scene_path, base + [f"insertion.{key}={hi:.6g}"]):
        return hi
    lo = 0.0
    for _ in range(BISECT_STEPS):
        mid = (lo + hi) / 2
        lo, hi = (mid, hi) if accepted(scene_path, base + [f"insertion.{key}={mid:.6g}"]) else (lo, mid)
    return lo if lo > 0 else None


def widest_gap(scene_path, cell: list[str]) -> float:
    """The widest above-bed gap (m, up to DROP_MAX_M) the checks accept for the cell; 0 when only gap 0 is."""
    return _highest(scene_path, cell + ["insertion.release=above_bed"], "gap", DROP_MAX_M) or 0.0


def hardest(scene_path, cell: list[str]) -> list[str]:
    """The overrides of the hardest arrival the checks accept for the cell (see the module's docstring)."""
    drop = _highest(scene_path, cell + ["insertion.release=fixed"], "drop_height", DROP_MAX_M)
    if drop is not None:
        return ["insertion.release=fixed", f"insertion.drop_height={drop:.6g}"]
    return ["insertion.release=above_bed", f"insertion.gap={widest_gap(scene_path, cell):.6g}"]


def gap_levels(scene_path, cell: list[str], n: int = 3) -> list[float]:
    """n above-bed gaps from 0 to the widest accepted, closer together near 0 where the packing changes most."""
    top = widest_gap(scene_path, cell)
    return sorted({round(top * (k / (n - 1)) ** 2, 6) for k in range(n)})


def describe(scene) -> str:
    """The arrival of a loaded scene in words."""
    ins = scene["insertion"]
    if ins["release"] == "fixed":
        return f"fixed release from {ins['drop_height']:.3g} m"
    gap = ins["gap"]
    return "released on the bed's top" + (" (gap: one d_max)" if gap is None else f", gap {gap:.3g} m")


def given_by_scene(scene) -> list[str]:
    """The arrival keys the scene file or --set gave (as opposed to left at their defaults)."""
    return [f"insertion.{k}" for k in ARRIVAL_KEYS if f"insertion.{k}" in scene.given]

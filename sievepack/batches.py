"""Overlap-free batches of spheres in the insertion region, drawn before the run (pure, seeded).

LIGGGHTS' fix insert/rate/region draws each batch inside the solver. LAMMPS' fix pour sets
its own batch size and interval from the region's height and the fall time, which would
change the protocol, so for LAMMPS sievepack draws the same batches here and the deck
creates them with create_atoms every interval: same batch size, same interval, same region,
same per-class number fractions, at rest.

Each batch is a random sequential addition: sphere classes are drawn by number fraction,
placed largest first at uniform random points with the whole sphere inside the region, and
a point closer than r_i + r_j to an accepted sphere is redrawn (up to ``max_attempts``).
"""
from __future__ import annotations

import math

import numpy as np

from sievepack.errors import SievepackError


def draw_types(n: int, number_fractions, rng: np.random.Generator) -> np.ndarray:
    """``n`` class indices (0-based) drawn by number fraction."""
    p = np.asarray(number_fractions, float)
    return rng.choice(len(p), size=n, p=p / p.sum())


def place_batch(radii: np.ndarray, region, rng: np.random.Generator, max_attempts: int = 500) -> np.ndarray:
    """Centres (n x 3) for spheres of ``radii`` inside ``region`` = (xlo, xhi, ylo, yhi, zlo, zhi), no overlaps."""
    xlo, xhi, ylo, yhi, zlo, zhi = region
    r_max = float(np.max(radii))
    cell = 2.0 * r_max  # any overlapping pair sits in the same or a neighbouring cell
    grid: dict[tuple[int, int, int], list[int]] = {}
    out = np.empty((len(radii), 3))
    order = np.argsort(-radii, kind="stable")
    for count, i in enumerate(order):
        r = radii[i]
        lo = np.array([xlo + r, ylo + r, zlo + r])
        hi = np.array([xhi - r, yhi - r, zhi - r])
        if np.any(hi < lo):
            raise SievepackError(f"the insertion region {region} is thinner than a sphere of radius {r:g} m")
        for _ in range(max_attempts):
            p = lo + rng.random(3) * (hi - lo)
            key = tuple((p // cell).astype(int))
            ok = True
            for dx in (-1, 0, 1):
                for dy in (-1, 0, 1):
                    for dz in (-1, 0, 1):
                        for j in grid.get((key[0] + dx, key[1] + dy, key[2] + dz), ()):
                            if np.sum((out[j] - p) ** 2) < (radii[j] + r) ** 2:
                                ok = False
                                break
                        if not ok:
                            break
                    if not ok:
                        break
                if not ok:
                    break
            if ok:
                out[i] = p
                grid.setdefault(key, []).append(i)
                break
        else:
            raise SievepackError(f"could not place sphere {count + 1} of {len(radii)} of a batch without overlap "
                                 f"after {max_attempts} attempts; lower insertion.volume_fraction")
    return out


def draw_batches(n: int, batch: int, radii, number_fractions, region, seed: int) -> list[tuple[np.ndarray, np.ndarray]]:
    """All batches of an n-sphere deposition: a list of (class indices, centres); the last may be smaller."""
    rng = np.random.default_rng(seed)
    radii = np.asarray(radii, float)
    types = draw_types(n, number_fractions, rng)
    out = []
    for start in range(0, n, batch):
        t = types[start:start + batch]
        out.append((t, place_batch(radii[t], region, rng)))
    return out


def batch_clearance_time(thickness: float, d_max: float, g: float = 9.81) -> float:
    """Seconds for a batch released at rest to fall clear of its own region (thickness + d_max)."""
    return math.sqrt(2.0 * (thickness + d_max) / g)

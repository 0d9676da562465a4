"""Overlap-free batches of spheres in the insertion region, drawn before the run (pure, seeded).

Both engines create the batches drawn here with create_atoms, one file per batch: the
solvers' own insertion (LIGGGHTS' fix insert/rate/region, LAMMPS' fix pour) picks each
sphere's class at random, so a specimen's grading would be left to chance. Here each batch
holds a fixed number of spheres of every class (gsd.counts.batch_counts), so every specimen
has exactly the class counts of its plan.

Each batch is a random sequential addition: spheres are placed largest first at uniform
random points with the whole sphere inside the region, and a point closer than r_i + r_j
to an accepted sphere is redrawn (up to ``max_attempts``). A batch released before the
previous one has left the region avoids it where it will be at that moment (free fall from
rest is exact in the velocity-Verlet integrators of both engines), and also the columns below
its spheres, which fall faster and would otherwise catch up with the new ones.
"""
from __future__ import annotations

import math

import numpy as np

from sievepack.errors import SievepackError


class NoRoomError(SievepackError):
    """A batch that random sequential addition cannot place; ``crowded`` when earlier batches took the room."""

    def __init__(self, message: str, crowded: bool):
        super().__init__(message)
        self.crowded = crowded


SHADOW_MARGIN = 0.02  # extra clearance, as a fraction of r_i + r_j, from spheres of earlier batches


def place_batch(radii: np.ndarray, region, rng: np.random.Generator, max_attempts: int = 500,
                falling: tuple[np.ndarray, np.ndarray] | None = None) -> np.ndarray:
    """Centres (n x 3) for spheres of ``radii`` inside ``region`` = (xlo, xhi, ylo, yhi, zlo, zhi), no overlaps.

    ``falling`` = (centres, radii) of spheres of earlier batches still in the region, where they
    are when this batch is created. They fall faster than the new spheres (which start at rest),
    so a new sphere is kept out of the column below each of them as well as clear of it: then no
    earlier sphere ever catches up with a new one in the air, and each batch falls undisturbed.
    """
    xlo, xhi, ylo, yhi, zlo, zhi = region
    f_pos, f_r = falling if falling is not None else (np.zeros((0, 3)), np.zeros(0))
    r_max = float(max(np.max(radii), np.max(f_r, initial=0.0)))
    cell = 2.0 * r_max * (1.0 + SHADOW_MARGIN)  # any pair that can touch sits in the same or a neighbouring cell
    grid: dict[tuple[int, int, int], list[int]] = {}
    columns: dict[tuple[int, int], list[int]] = {}
    for j, c in enumerate(f_pos):
        columns.setdefault((int(c[0] // cell), int(c[1] // cell)), []).append(j)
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
            if _fits(p, r, out, radii, grid, cell) and _out_of_shadow(p, r, f_pos, f_r, columns, cell):
                out[i] = p
                grid.setdefault(tuple((p // cell).astype(int)), []).append(i)
                break
        else:
            raise NoRoomError(f"could not place sphere {count + 1} of {len(radii)} of a batch without overlap "
                              f"after {max_attempts} attempts" + (
                                  ", clear of the earlier batches still in the region" if len(f_r) else
                                  "; lower insertion.volume_fraction"), crowded=bool(len(f_r)))
    return out


def _fits(p, r, out, radii, grid, cell) -> bool:
    kx, ky, kz = (p // cell).astype(int)
    for dx in (-1, 0, 1):
        for dy in (-1, 0, 1):
            for dz in (-1, 0, 1):
                for j in grid.get((kx + dx, ky + dy, kz + dz), ()):
                    if np.sum((out[j] - p) ** 2) < (radii[j] + r) ** 2:
                        return False
    return True


def _out_of_shadow(p, r, f_pos, f_r, columns, cell) -> bool:
    kx, ky = int(p[0] // cell), int(p[1] // cell)
    for dx in (-1, 0, 1):
        for dy in (-1, 0, 1):
            for j in columns.get((kx + dx, ky + dy), ()):
                reach = (f_r[j] + r) * (1.0 + SHADOW_MARGIN)
                if (f_pos[j, 0] - p[0]) ** 2 + (f_pos[j, 1] - p[1]) ** 2 < reach ** 2 and f_pos[j, 2] > p[2] - reach:
                    return False
    return True


def place_batches(batch_class_counts, radii, region, seed: int, interval_s: float = math.inf,
                  accel: float = 9.81) -> list[tuple[np.ndarray, np.ndarray]]:
    """Every batch of a deposition: a list of (class indices, centres), batch b holding
    ``batch_class_counts[b][k]`` spheres of class k (radius ``radii[k]``).

    Batches are created ``interval_s`` apart and fall from rest at ``accel`` (m/s^2: g, or
    g (1 - alpha) under local damping), so where earlier ones are at each creation is known;
    those still in the region are avoided (see :func:`place_batch`).
    """
    rng = np.random.default_rng(seed)
    radii = np.asarray(radii, float)
    zlo = region[4]
    out = []
    for b, row in enumerate(np.asarray(batch_class_counts, np.int64)):
        types = np.repeat(np.arange(len(radii)), row)
        rng.shuffle(types)
        pos, rad = [], []
        for back, (t_prev, c_prev) in enumerate(reversed(out), start=1):
            drop = 0.5 * accel * (back * interval_s) ** 2
            if not math.isfinite(drop):
                break
            z = c_prev[:, 2] - drop
            r_prev = radii[t_prev]
            inside = z + r_prev > zlo
            if not np.any(inside):
                break  # older batches are lower still
            pos.append(np.column_stack([c_prev[inside, :2], z[inside]]))
            rad.append(r_prev[inside])
        falling = (np.concatenate(pos), np.concatenate(rad)) if pos else None
        out.append((types, place_batch(radii[types], region, rng, falling=falling)))
    return out


def batch_clearance_time(thickness: float, d_max: float, g: float = 9.81) -> float:
    """Seconds for a batch released at rest to fall clear of its own region (thickness + d_max)."""
    return math.sqrt(2.0 * (thickness + d_max) / g)

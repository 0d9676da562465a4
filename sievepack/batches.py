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
from scipy.spatial import cKDTree

from sievepack.errors import SievepackError


class NoRoomError(SievepackError):
    """A batch that random sequential addition cannot place; ``crowded`` when earlier batches took the room."""

    def __init__(self, message: str, crowded: bool):
        super().__init__(message)
        self.crowded = crowded


SHADOW_MARGIN = 0.02  # extra clearance, as a fraction of r_i + r_j, from spheres of earlier batches


CANDIDATES = 8       # random points tried at once for one sphere
REBUILD = 256        # spheres placed between rebuilds of the k-d tree of accepted ones


class _Accepted:
    """The spheres of a batch placed so far: a k-d tree of most of them, the latest few checked directly."""

    def __init__(self, n: int):
        self.pos, self.r = np.empty((n, 3)), np.empty(n)
        self.m = self.built = 0
        self.tree, self.r_max = None, 0.0

    def add(self, p, r) -> None:
        self.pos[self.m], self.r[self.m] = p, r
        self.m += 1
        if self.m - self.built >= REBUILD:
            self.tree = cKDTree(self.pos[:self.m])
            self.built, self.r_max = self.m, float(self.r[:self.m].max())

    def clear(self, cand: np.ndarray, r: float) -> np.ndarray:
        """Which candidate centres keep a sphere of radius ``r`` clear of every accepted one."""
        ok = np.ones(len(cand), bool)
        if self.m > self.built:
            pos, rad = self.pos[self.built:self.m], self.r[self.built:self.m]
            d2 = np.sum((cand[:, None, :] - pos[None]) ** 2, axis=2)
            ok &= np.all(d2 >= (rad[None] + r) ** 2, axis=1)
        if self.tree is not None:
            for c in np.flatnonzero(ok):
                near = self.tree.query_ball_point(cand[c], r + self.r_max)
                if near:
                    d2 = np.sum((self.pos[near] - cand[c]) ** 2, axis=1)
                    ok[c] = bool(np.all(d2 >= (self.r[near] + r) ** 2))
        return ok


def _out_of_shadow(cand: np.ndarray, r: float, f_pos: np.ndarray, f_r: np.ndarray) -> np.ndarray:
    """Which candidates are clear of every earlier falling sphere and of the column below it."""
    if not len(f_r):
        return np.ones(len(cand), bool)
    reach = (f_r[None] + r) * (1.0 + SHADOW_MARGIN)
    h2 = np.sum((cand[:, None, :2] - f_pos[None, :, :2]) ** 2, axis=2)
    blocked = (h2 < reach ** 2) & (f_pos[None, :, 2] > cand[:, None, 2] - reach)
    return ~np.any(blocked, axis=1)


def place_batch(radii: np.ndarray, region, rng: np.random.Generator, max_attempts: int = 500,
                falling: tuple[np.ndarray, np.ndarray] | None = None) -> np.ndarray:
    """Centres (n x 3) for spheres of ``radii`` inside ``region`` = (xlo, xhi, ylo, yhi, zlo, zhi), no overlaps.

    ``falling`` = (centres, radii) of spheres of earlier batches still in the region, where they
    are when this batch is created. They fall faster than the new spheres (which start at rest),
    so a new sphere is kept out of the column below each of them as well as clear of it: then no
    earlier sphere ever catches up with a new one in the air, and each batch falls undisturbed.
    Candidate points are drawn CANDIDATES at a time and the first that fits is kept.
    """
    xlo, xhi, ylo, yhi, zlo, zhi = region
    f_pos, f_r = falling if falling is not None else (np.zeros((0, 3)), np.zeros(0))
    radii = np.asarray(radii, float)
    out = np.empty((len(radii), 3))
    accepted = _Accepted(len(radii))
    order = np.argsort(-radii, kind="stable")
    for count, i in enumerate(order):
        r = radii[i]
        lo = np.array([xlo + r, ylo + r, zlo + r])
        hi = np.array([xhi - r, yhi - r, zhi - r])
        if np.any(hi < lo):
            raise SievepackError(f"the insertion region {region} is thinner than a sphere of radius {r:g} m")
        tried = 0
        while tried < max_attempts:
            k = min(CANDIDATES, max_attempts - tried)
            cand = lo + rng.random((k, 3)) * (hi - lo)
            fits = np.flatnonzero(_out_of_shadow(cand, r, f_pos, f_r) & accepted.clear(cand, r))
            if len(fits):
                out[i] = cand[fits[0]]
                accepted.add(out[i], r)
                break
            tried += k
        else:
            raise NoRoomError(f"could not place sphere {count + 1} of {len(radii)} of a batch without overlap "
                              f"after {max_attempts} attempts" + (
                                  ", clear of the earlier batches still in the region" if len(f_r) else
                                  "; lower insertion.volume_fraction"), crowded=bool(len(f_r)))
    return out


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

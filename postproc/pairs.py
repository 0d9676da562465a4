"""Sphere pairs closer than a multiple of their radii sum (pure functions, metres).

One search serves the geometric contacts (factor 1 + tolerance) and the bond-order neighbours
(factor 1.2). A single k-d tree query at the reach of the two largest spheres would, in a wide
grading (size ratio 16 and more), gather thousands of candidates around every fine; the spheres
are therefore split into radius classes no wider than a factor of 2, and each pair of classes is
searched at the reach of its own largest radii. Every search is scipy's compiled one, returning
arrays, so there is no Python loop over spheres.
"""
from __future__ import annotations

import numpy as np
from scipy.spatial import cKDTree

CLASS_RATIO = 2.0  # largest over smallest radius within one search class


def pairs_within(pos, r, factor: float, periodic_lengths=None) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """Every pair i < j with centre distance <= ``factor`` (r_i + r_j), as (i, j, vector j - i).

    ``periodic_lengths`` = (Lx, Ly) wraps x and y with those periods (the vector is then the
    minimum image); z stays open. The pairs come in no particular order.
    """
    pos = np.asarray(pos, float)
    r = np.asarray(r, float)
    empty = (np.zeros(0, np.int64), np.zeros(0, np.int64), np.zeros((0, 3)))
    if len(r) < 2:
        return empty
    p, boxsize = _wrapped(pos, r, factor, periodic_lengths)
    groups = radius_classes(r)
    trees = [cKDTree(p[g], boxsize=boxsize) for g in groups]
    top = [float(r[g].max()) for g in groups]
    found_i, found_j = [], []
    for a, ga in enumerate(groups):
        for b in range(a, len(groups)):
            reach = factor * (top[a] + top[b])
            if a == b:
                pr = trees[a].query_pairs(reach, output_type="ndarray")
                found_i.append(ga[pr[:, 0]])
                found_j.append(ga[pr[:, 1]])
            else:
                m = trees[a].sparse_distance_matrix(trees[b], reach, output_type="ndarray")
                found_i.append(ga[m["i"]])
                found_j.append(groups[b][m["j"]])
    i, j = np.concatenate(found_i), np.concatenate(found_j)
    if len(i) == 0:
        return empty
    i, j = np.minimum(i, j), np.maximum(i, j)
    vec = p[j] - p[i]
    if boxsize is not None:
        vec[:, :2] -= np.round(vec[:, :2] / boxsize[:2]) * boxsize[:2]
    keep = np.einsum("ij,ij->i", vec, vec) <= (factor * (r[i] + r[j])) ** 2
    return i[keep], j[keep], vec[keep]


def radius_classes(r) -> list[np.ndarray]:
    """Indices of the spheres in each radius class [r_min 2^k, r_min 2^(k+1)), smallest class first."""
    r = np.asarray(r, float)
    cls = np.floor(np.log(r / r.min()) / np.log(CLASS_RATIO) + 1e-12).astype(int)
    return [np.flatnonzero(cls == c) for c in np.unique(cls)]


def _wrapped(pos, r, factor, periodic_lengths):
    """Positions shifted into a k-d tree's periodic box [0, L) (z open: a period longer than any reach)."""
    if periodic_lengths is None:
        return pos, None
    lx, ly = (float(v) for v in periodic_lengths)
    reach = 2.0 * factor * float(r.max())
    z = pos[:, 2] - pos[:, 2].min() + reach
    boxsize = np.array([lx, ly, float(np.ptp(pos[:, 2])) + 4.0 * reach + 1.0])
    x, y = np.mod(pos[:, 0], lx), np.mod(pos[:, 1], ly)
    # a tiny negative coordinate wraps to exactly L in floating point, which the tree refuses
    x[x >= lx] = 0.0
    y[y >= ly] = 0.0
    return np.column_stack([x, y, z]), boxsize

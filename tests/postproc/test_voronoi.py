"""Radical Voronoi local porosity, computed by LAMMPS in-process, on packings with known answers."""
import numpy as np
import pytest

from postproc.voronoi import cell_volumes, local_porosity


def test_radical_voronoi_local_porosity_of_fcc_is_exact():
    a, n = 0.02 * np.sqrt(2), 5
    base = np.array([[0, 0, 0], [0.5, 0.5, 0], [0.5, 0, 0.5], [0, 0.5, 0.5]])
    pts = np.array([(np.array([i, j, k]) + b) * a for i in range(n) for j in range(n) for k in range(n)
                    for b in base]) + a / 4
    r = np.full(len(pts), 0.01)
    side = n * a
    out = local_porosity(pts, r, ((0, side),) * 3, ((a, side - a),) * 3)
    assert out["n_spheres"] > 50
    assert out["porosity_mean"] == pytest.approx(1 - np.pi / (3 * np.sqrt(2)), abs=1e-12)
    assert out["porosity_std"] < 1e-12


def test_radical_voronoi_cells_tile_the_box_for_mixed_sizes():
    rng = np.random.default_rng(3)
    pts, radii = [], []
    while len(pts) < 150:  # random non-overlapping spheres of two sizes
        r = rng.choice([0.004, 0.01])
        p = rng.uniform(r, 0.1 - r, 3)
        if all(np.linalg.norm(p - q) >= r + s for q, s in zip(pts, radii)):
            pts.append(p)
            radii.append(r)
    vol = cell_volumes(np.array(pts), np.array(radii), ((0, 0.1),) * 3)
    assert vol.sum() == pytest.approx(0.1 ** 3, rel=1e-9)
    # A radical cell always contains its own sphere.
    assert np.all(vol > 4 / 3 * np.pi * np.array(radii) ** 3)

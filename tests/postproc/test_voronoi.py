"""Radical Voronoi local porosity, computed by LAMMPS in-process, on packings with known answers."""
import numpy as np
import pytest

from postproc.voronoi import cell_volumes, local_porosity


def _fcc(n: int, a: float) -> np.ndarray:
    """Centres of an n x n x n FCC crystal of lattice constant a, a quarter cell in from the origin."""
    base = np.array([[0, 0, 0], [0.5, 0.5, 0], [0.5, 0, 0.5], [0, 0.5, 0.5]])
    return np.array([(np.array([i, j, k]) + b) * a for i in range(n) for j in range(n) for k in range(n)
                     for b in base]) + a / 4


def test_radical_voronoi_local_porosity_of_fcc_is_exact():
    a, n = 0.02 * np.sqrt(2), 5
    pts = _fcc(n, a)
    r = np.full(len(pts), 0.01)
    side = n * a
    out = local_porosity(pts, r, ((0, side),) * 3, ((a, side - a),) * 3)
    assert out["n_spheres"] > 50
    assert out["porosity_mean"] == pytest.approx(1 - np.pi / (3 * np.sqrt(2)), abs=1e-12)
    assert out["porosity_std"] < 1e-12


def test_a_periodic_sides_cells_are_cut_by_the_images_across_it():
    # an FCC crystal whose x and y sides are periodic: the cells at a side are a^3/4 like every other, and
    # all of them tile the box (without the images across the sides they ran on to its faces: 1.2x the box)
    a, n = 0.02 * np.sqrt(2), 5
    pts = _fcc(n, a)
    r = np.full(len(pts), 0.01)
    side = n * a
    vol = cell_volumes(pts, r, ((0, side),) * 3, periodic_xy=True)
    assert vol.sum() == pytest.approx(side ** 3, rel=1e-9)
    inner = (pts[:, 2] > a) & (pts[:, 2] < side - a)  # away from the two walls in z
    assert np.allclose(vol[inner], a ** 3 / 4, rtol=1e-9)
    at_side = inner & ((pts[:, 0] < a / 2) | (pts[:, 1] < a / 2))
    assert at_side.sum() > 20
    out = local_porosity(pts, r, ((0, side),) * 3, ((0, side), (0, side), (a, side - a)), periodic_xy=True)
    assert out["porosity_cells"] == pytest.approx(1 - np.pi / (3 * np.sqrt(2)), abs=1e-12)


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


def _binary_crystal(cells: int):
    """Jittered FCC of spheres r = 0.5 with a fine (r = 0.2) in every octahedral hole: dense, two sizes."""
    a = np.sqrt(2.0)
    grid = np.array([[i, j, k] for i in range(cells) for j in range(cells) for k in range(cells)], float)
    big = ((grid[:, None, :] + np.array([[0, 0, 0], [0.5, 0.5, 0], [0.5, 0, 0.5], [0, 0.5, 0.5]])[None]) * a)
    holes = ((grid[:, None, :] + np.array([[0.5, 0.5, 0.5], [0.5, 0, 0], [0, 0.5, 0], [0, 0, 0.5]])[None]) * a)
    pos = np.concatenate([big.reshape(-1, 3), holes.reshape(-1, 3)]) + a / 4
    r = np.concatenate([np.full(big.size // 3, 0.5), np.full(holes.size // 3, 0.2)])
    return pos + np.random.default_rng(5).normal(0, 0.02, pos.shape), r, cells * a


@pytest.mark.parametrize("periodic", [False, True])
def test_core_cells_from_the_halo_and_the_slab_processes_are_the_whole_beds(monkeypatch, periodic):
    # local_porosity tessellates only the core and a halo, in two processes when large; the core
    # cells must be those of the tessellation of every sphere in one piece
    from postproc import voronoi

    pos, r, side = _binary_crystal(9)
    box = ((0, side),) * 3
    core = ((1.5, side - 1.5),) * 3 if not periodic else ((0, side), (0, side), (4.5, side - 4.5))
    whole = cell_volumes(pos, r, box, periodic)
    monkeypatch.setattr(voronoi, "PARALLEL_MIN_SPHERES", 1)
    monkeypatch.setattr(voronoi, "VORONOI_HALO_DMAX", 1.5)  # a thinner halo than the default still suffices here
    if len(voronoi.os.sched_getaffinity(0)) < 2:
        pytest.skip("one core: no second slab process")
    inside = voronoi._in_box(pos, core)
    out = local_porosity(pos, r, box, core, periodic)
    vs = 4 / 3 * np.pi * r[inside] ** 3
    assert out["n_spheres"] == inside.sum() > 500
    assert out["porosity_cells"] == pytest.approx(1 - vs.sum() / whole[inside].sum(), abs=1e-12)
    assert out["porosity_mean"] == pytest.approx(np.mean(1 - vs / whole[inside]), abs=1e-12)

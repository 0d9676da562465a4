"""Specimen metrics on specimens whose answers are known in closed form."""
import math

import numpy as np
import pytest

from postproc import metrics as M
from postproc.geometry import disk_rect_area, slab_volume, sphere_box_volume


def simple_cubic(n, d=1.0):
    g = (np.arange(n) + 0.5) * d
    x, y, z = np.meshgrid(g, g, g, indexing="ij")
    return np.column_stack([x.ravel(), y.ravel(), z.ravel()]), np.full(n ** 3, d / 2), n * d


def fcc(n, d=1.0):
    a = d * math.sqrt(2.0)
    basis = np.array([[0, 0, 0], [0.5, 0.5, 0], [0.5, 0, 0.5], [0, 0.5, 0.5]]) * a
    cells = np.array([[i, j, k] for i in range(n) for j in range(n) for k in range(n)]) * a
    pos = (cells[:, None, :] + basis[None, :, :]).reshape(-1, 3) + a / 4
    return pos, np.full(len(pos), d / 2), n * a


def test_sphere_box_volume_is_exact_for_cut_spheres():
    r = np.array([1.0, 1.0, 1.0])
    v = sphere_box_volume([0, 0.5, 2], [0, 2, 2], [0, 2, 2], r, ((0, 5), (0, 5), (0, 5)))
    cap = math.pi * 0.5 ** 2 * (3 - 0.5) / 3
    assert v == pytest.approx([math.pi / 6, 4 / 3 * math.pi - cap, 4 / 3 * math.pi], rel=1e-6)
    assert disk_rect_area(0, 0, 1, -1, 1, -1, 1) == pytest.approx(math.pi)
    assert slab_volume([0], [1], -1, 0)[0] == pytest.approx(2 / 3 * math.pi)


@pytest.mark.parametrize("lattice,porosity,z", [(simple_cubic, 1 - math.pi / 6, 6), (fcc, 1 - math.pi / (3 * math.sqrt(2)), 12)])
def test_lattice_porosity_and_coordination(lattice, porosity, z):
    pos, r, side = lattice(8)
    # The measurement box spans whole lattice cells well inside the crystal.
    cell = side / 8
    box = ((2 * cell, 6 * cell), (2 * cell, 6 * cell), (2 * cell, 6 * cell))
    assert M.porosity_in_box(pos[:, 0], pos[:, 1], pos[:, 2], r, box) == pytest.approx(porosity, abs=1e-6)
    pairs = M.geometric_contacts(pos, r, tolerance=1e-9)
    coord, zw = M.coordination(len(r), pairs)
    inner = np.all((pos > 1.2 * cell) & (pos < side - 1.2 * cell), axis=1)
    assert np.all(zw[inner] == z)


def test_eq15_porosity_of_a_simple_cubic_box():
    pos, r, side = simple_cubic(6)
    # Columns of side d/2 sit d/(2 sqrt 2) off every sphere axis: the surface there is
    # the top layer's centre plus sqrt(r^2 - d^2/8) = d/(2 sqrt 2).
    p, h = M.porosity_paper(pos[:, 0], pos[:, 1], pos[:, 2], r, ((0, side), (0, side)), 0.0, "tops")
    assert h == pytest.approx(side - 0.5 + 1 / (2 * math.sqrt(2)))
    assert p == pytest.approx(1 - (math.pi / 6) * side / h)
    p_max, h_max = M.porosity_paper(pos[:, 0], pos[:, 1], pos[:, 2], r, ((0, side), (0, side)), 0.0, "max")
    assert h_max == pytest.approx(side) and p_max == pytest.approx(1 - math.pi / 6)


def test_lattice_rdf_peaks_and_isotropic_fabric():
    pos, r, side = fcc(8)
    g = M.rdf(pos, r, ((0, side), (0, side)), 0.0, side, dr=0.02, r_max=2.2)
    x, gv = np.array(g["r_over_d"]), np.array(g["g"])
    # FCC shells at d, sqrt(2) d and sqrt(3) d (d = nearest-neighbour distance), nothing between them.
    for shell in (1.0, math.sqrt(2), math.sqrt(3)):
        assert gv[np.abs(x - shell) < 0.03].max() > 3
    for gap in (0.7, 1.2, 1.6):
        assert gv[np.abs(x - gap) < 0.03].max() == 0
    assert g["peaks"]["first"]["r_over_d"] == pytest.approx(1.0, abs=0.02)
    assert g["peaks"]["second_sqrt3"]["r_over_d"] == pytest.approx(math.sqrt(3), abs=0.02)
    pairs = M.geometric_contacts(pos, r, tolerance=1e-9)
    f = M.fabric_tensor(pos[pairs[:, 1]] - pos[pairs[:, 0]])
    assert np.allclose(f["tensor"], np.eye(3) / 3, atol=0.01)
    assert abs(f["anisotropy_vertical"]) < 0.01 and f["anisotropy_horizontal"] < 0.01


def test_random_gas_rdf_is_one():
    rng = np.random.default_rng(4)
    side = 20.0
    pos = rng.random((20000, 3)) * side
    g = M.rdf(pos, np.full(len(pos), 0.5), ((0, side), (0, side)), 0.0, side, dr=0.1, r_max=3.0, max_refs=4000)
    gv = np.array(g["g"])[5:]
    assert np.mean(gv) == pytest.approx(1.0, abs=0.03)
    assert np.all(np.abs(gv - 1) < 0.25)


def test_two_touching_spheres_fabric_along_their_axis():
    pos = np.array([[0, 0, 0], [0, 0, 1.0]])
    pairs = M.geometric_contacts(pos, np.array([0.5, 0.5]), tolerance=1e-9)
    f = M.fabric_tensor(pos[pairs[:, 1]] - pos[pairs[:, 0]])
    assert np.allclose(f["tensor"], np.diag([0, 0, 1]))
    assert f["anisotropy_vertical"] == pytest.approx(1.0)


def test_stability_ratio_definitions():
    f = np.array([[0, 0, 1.0], [0, 0, 3.0]])
    assert M.stability_ratio(f, [4.0, 4.0], [2.0], 2, 1, "mean") == pytest.approx(2.0 / (10 / 3))
    assert M.stability_ratio(f, [4.0, 4.0], [2.0], 2, 1, "sum") == pytest.approx(0.4)


def test_surface_choice_changes_porosity():
    pos, r, side = simple_cubic(4)
    fp = ((0, side), (0, side))
    tops = M.porosity_paper(*pos.T, r, fp, 0.0, "tops")[0]
    centres = M.porosity_paper(*pos.T, r, fp, 0.0, "centres")[0]
    assert centres < tops



def test_eq15_is_not_applicable_to_a_thin_bed_or_an_impossible_value():
    from postproc.metrics import EQ15_MIN_DEPTH_DMAX, eq15_not_applicable

    assert eq15_not_applicable(0.38, 10 * 0.02, 0.02) is None
    thin = eq15_not_applicable(0.22, 0.99 * EQ15_MIN_DEPTH_DMAX * 0.02, 0.02)
    assert thin and "largest diameters deep" in thin
    assert eq15_not_applicable(0.38, 1.01 * EQ15_MIN_DEPTH_DMAX * 0.02, 0.02) is None
    assert "impossible" in eq15_not_applicable(-0.14, 1.0, 0.02)
    assert "impossible" in eq15_not_applicable(1.0, 1.0, 0.02)


def test_rattlers_by_class_weighs_by_mass():
    from postproc.metrics import rattlers_by_class

    r = np.array([0.001] * 8 + [0.004] * 2)
    zw = np.array([0] * 6 + [3, 3] + [4, 5])  # six of eight fines loose, the coarse ones loaded
    out = rattlers_by_class(zw, r, np.array([1] * 8 + [2] * 2))
    fine, coarse = out["rattlers_by_class"]
    assert fine["rattler_fraction"] == 0.75 and coarse["rattler_fraction"] == 0.0
    assert out["rattler_mass_fraction"] == pytest.approx(6 / (8 + 2 * 64))
    assert fine["mass_fraction"] + coarse["mass_fraction"] == pytest.approx(1.0)
    # without types the classes are the distinct radii
    assert rattlers_by_class(zw, r)["rattlers_by_class"] == out["rattlers_by_class"]


@pytest.mark.parametrize("lattice", ["fcc", "sc"])
@pytest.mark.parametrize("digits", [17, 12, 6])
def test_touching_lattices_keep_their_contacts_when_written_with_few_digits(digits, lattice):
    pos, r, _ = fcc(4) if lattice == "fcc" else simple_cubic(5)
    rounded = np.array([[float(f"{v:.{digits}g}") for v in row] for row in pos])
    exact = M.coordination(len(r), M.geometric_contacts(pos, r, 1e-9))[0]["coordination_mean"]
    got = M.coordination(len(r), M.geometric_contacts(rounded, r, M.CONTACT_TOLERANCE))[0]["coordination_mean"]
    assert got == pytest.approx(exact)
    # a random gap of 0.1 % is no contact
    apart = pos * 1.001
    assert len(M.geometric_contacts(apart, r, M.CONTACT_TOLERANCE)) == 0


def test_a_sphere_resting_exactly_on_the_floor_touches_it_with_a_tolerance():
    n, _ = M.wall_contacts([0.5], [0.5], [0.01], [0.01], ((0, 1), (0, 1)), 0.0, True)
    assert n.tolist() == [0]  # exactly touching: zero overlap
    n, ov = M.wall_contacts([0.5], [0.5], [0.01], [0.01], ((0, 1), (0, 1)), 0.0, True, M.CONTACT_TOLERANCE)
    assert n.tolist() == [1] and ov.tolist() == [0.0]


def test_density_state_beside_every_porosity():
    m = {"porosity_bulk": 0.375, "porosity_core": 0.375, "porosity_paper": None, "voronoi": {"porosity_cells": 0.4}}
    st = M.density_state(m, 0.5, 0.9)
    assert st["porosity_bulk"] == {"porosity": 0.375, "void_ratio": 0.6, "solid_fraction": 0.625}
    assert st["porosity_paper"]["void_ratio"] is None
    assert st["voronoi.porosity_cells"]["void_ratio"] == pytest.approx(2 / 3)
    assert st["relative_density"] == pytest.approx(0.75)  # (0.9 - 0.6) / (0.9 - 0.5)
    assert M.density_state(m, None, None)["relative_density"] is None
    assert "no core box" in M.density_state({"porosity_bulk": None}, 0.5, 0.9)["relative_density_note"]


def _cubic_lattice(n_xy, n_z, spacing=1.0, r=0.5, jitter=0.0, rng=None, offset=(0.0, 0.0)):
    g = np.arange(n_xy) * spacing
    gz = (np.arange(n_z) + 0.5) * spacing
    X, Y, Z = np.meshgrid(g, g, gz, indexing="ij")
    pos = np.column_stack([X.ravel() + offset[0], Y.ravel() + offset[1], Z.ravel()])
    if jitter:
        pos = pos + rng.uniform(-jitter, jitter, pos.shape)
    L = n_xy * spacing
    pos[:, :2] %= L  # wrapped, as a dump holds them
    return pos, np.full(len(pos), r), L


def test_a_periodic_box_counts_the_images_of_spheres_crossing_its_sides():
    # simple cubic, the cell's sides cut through a column of spheres: 1 - pi/6 only with the images
    pos, r, L = _cubic_lattice(6, 10)
    box = ((0, L), (0, L), (2, 8))
    wrapped = M.porosity_in_box(pos[:, 0], pos[:, 1], pos[:, 2], r, box)
    imaged = M.porosity_in_box(*M.periodic_images(pos[:, 0], pos[:, 1], pos[:, 2], r, ((0, L), (0, L))), box)
    assert imaged == pytest.approx(1 - math.pi / 6, abs=1e-6)
    assert wrapped > imaged + 0.05


def test_the_porosity_interval_covers_jittered_lattices_and_reads_its_scaling_from_many_grids():
    # Jittered lattices with a random offset: stationary, mean porosity exactly the lattice's, so the
    # 95 % interval must contain it in about 95 % of specimens (at least 33 of 40 here, binomial 3.6 sigma).
    # (A lattice is the most anti-correlated packing there is; on it the interval is wide, not wrong.)
    rng = np.random.default_rng(7)
    hits, widths = 0, []
    for _ in range(40):
        pos, r, L = _cubic_lattice(7, 7, spacing=1.0, r=0.4, jitter=0.1, rng=rng, offset=rng.uniform(0, 1, 2))
        spheres = M.periodic_images(pos[:, 0], pos[:, 1], pos[:, 2], r, ((0, L), (0, L)))
        box = ((0, L), (0, L), (0.5, 6.5))
        est = M.porosity_in_box(*spheres, box)
        u = M.porosity_uncertainty(*spheres, box, d_mean=0.8, d_max=0.8)
        widths.append(u["half_width"])
        hits += abs(est - (1 - 4 / 3 * math.pi * 0.4 ** 3)) <= u["half_width"]
    assert hits >= 33 and min(widths) > 0
    assert u["grids"] >= M.BLOCK_GRIDS_MIN and u["half_width"] == pytest.approx(M.COVERAGE_Z * u["standard_error"])
    grids = M.block_grids(box, 1.2)
    assert len(set(grids)) == len(grids) and all(np.prod(n) >= M.BLOCKS_MIN for n in grids)
    assert all(L / k >= 1.2 for n in grids for L, k in zip((7, 7, 6), n))
    # each block's porosity exact: a grid's blocks average to the box's porosity
    p = M.block_porosities(*spheres, box, grids[0])
    assert p.mean() == pytest.approx(est, abs=1e-5)  # 24-point quadrature in the blocks


def _random_spheres(rng, n, L, d=1.0):
    """n spheres of diameter d added at random where they fit, in a cell periodic on all sides (a
    stationary packing: replicates differ only by chance)."""
    pos = np.empty((0, 3))
    while len(pos) < n:
        p = rng.uniform(0, L, 3)
        gap = pos - p
        gap -= L * np.round(gap / L)
        if not len(pos) or np.min(np.einsum("ij,ij->i", gap, gap)) >= d * d:
            pos = np.vstack([pos, p])
    return pos


def test_the_slab_interval_of_a_periodic_core_is_the_scatter_of_replicates():
    # the replicate check of docs/interval.md in miniature: 30 random packings of one cell, the core a
    # slab of the whole period; the seeds' spread against the mean standard error one run claims
    L, box = 8.0, ((0, 8.0), (0, 8.0), (2.0, 6.0))
    por, se = [], []
    for seed in range(30):
        pos = _random_spheres(np.random.default_rng(seed), 280, L)
        r = np.full(len(pos), 0.5)
        por.append(M.porosity_in_box(*M.periodic_images(pos[:, 0], pos[:, 1], pos[:, 2], r, box[:2]), box))
        u = M.slab_porosity_uncertainty(pos[:, 2], r, box, d_max=1.0)
        assert u["half_width"] == pytest.approx(M.COVERAGE_Z * u["standard_error"]) and u["grids"] == M.SLABS_MAX - 1
        se.append(u["standard_error"])
    assert 0.67 <= np.std(por, ddof=1) / np.mean(se) <= 1.5
    # each slab's porosity exact: the profile the slabs are cut from averages to the box's porosity
    _, profile = M.porosity_profile(pos[:, 2], r, box[:2], 2.0, 6.0, 4.0 / M.SLAB_BINS)
    assert profile.mean() == pytest.approx(por[-1], abs=1e-9)


def test_a_periodic_core_thinner_than_the_largest_grain_has_no_slab_interval():
    pos, r, L = _cubic_lattice(6, 4)
    u = M.slab_porosity_uncertainty(pos[:, 2], r, ((0, L), (0, L), (1.0, 1.8)), d_max=1.0)
    assert u["half_width"] is None and u["standard_error"] is None and "replicate seeds" in u["note"]


def test_a_box_too_small_for_blocks_has_no_interval_and_says_why():
    pos, r, L = _cubic_lattice(2, 2)
    u = M.porosity_uncertainty(pos[:, 0], pos[:, 1], pos[:, 2], r, ((0, 2), (0, 2), (0, 2)), d_mean=1.0, d_max=1.0)
    assert u["half_width"] is None and "under the 3 its spread's scaling needs" in u["note"]
    # a slab thinner than the largest grain: no interval from one run, however wide it is
    pos, r, L = _cubic_lattice(12, 2)
    u = M.porosity_uncertainty(pos[:, 0], pos[:, 1], pos[:, 2], r, ((0, 12), (0, 12), (0.2, 0.9)), d_mean=0.3, d_max=1.0)
    assert u["half_width"] is None and "replicate seeds" in u["note"]


def test_rdf_of_a_periodic_bed_with_spheres_in_flight_far_above_it():
    # a limits cell stopped with three spheres 0.4-1 m over a 0.22 m bed: the periodic RDF must not fail on them
    from postproc.metrics import rdf
    gen = np.random.default_rng(3)
    bed = np.column_stack([gen.uniform(0, 0.1, 400), gen.uniform(0, 0.1, 400), gen.uniform(0.005, 0.2, 400)])
    flying = np.array([[0.05, 0.05, 0.44], [0.02, 0.07, 0.57], [0.08, 0.01, 1.04]])
    pos = np.vstack([bed, flying])
    g = rdf(pos, np.full(len(pos), 0.005), ((0, 0.1), (0, 0.1)), 0.0, 0.22, periodic=True)
    assert g["n_refs"] == len(pos) and np.isfinite(g["g"]).all()
    # the wrap in z adds no pair: the same bed without the flying spheres counts the same bed pairs
    alone = rdf(bed, np.full(len(bed), 0.005), ((0, 0.1), (0, 0.1)), 0.0, 0.22, periodic=True)
    assert len(alone["g"]) == len(g["g"])

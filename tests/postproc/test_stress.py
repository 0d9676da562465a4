"""Love-Weber stress and what consolidation reads off a level: hand-made contacts with known answers."""
import math

import numpy as np
import pytest

from postproc import stress as S


def test_a_column_pressed_along_z_reads_its_force_over_its_area_and_nothing_sideways():
    # two spheres of radius 0.5 stacked in a unit box, pushed together by 10 N: sigma_zz = f l / V = 10 Pa
    s = S.love_weber([[0.0, 0.0, 10.0]], [[0.0, 0.0, 1.0]], [[0.5, 0.5, 0.5]], ((0, 1), (0, 1), (0, 1)))
    assert s["zz"] == pytest.approx(10.0) and s["xx"] == 0.0 and s["xz"] == 0.0 and s["contacts"] == 1
    # a contact whose midpoint lies outside the box does not count
    assert S.love_weber([[0, 0, 10.0]], [[0, 0, 1.0]], [[0.5, 0.5, 1.5]], ((0, 1), (0, 1), (0, 1)))["contacts"] == 0


def test_an_isotropic_set_of_contacts_reads_k0_one_and_a_uniaxial_one_zero():
    d = np.eye(3)
    iso = S.love_weber(d * 3.0, d, np.full((3, 3), 0.5), ((0, 1), (0, 1), (0, 1)))
    assert S.k0(iso) == pytest.approx(1.0) and S.mean_stress(iso) == pytest.approx(3.0)
    assert S.k0({"xx": 0.0, "yy": 0.0, "zz": 5.0}) == 0.0
    assert S.k0({"xx": 1.0, "yy": 1.0, "zz": 0.0}) is None


def test_compression_index_is_the_slope_per_decade_and_none_where_it_cannot_be_read():
    ci = S.compression_indices([1e4, 1e5, 1e5, 5e4, None], [0.70, 0.65, 0.64, 0.645, 0.6])
    assert ci[0] == pytest.approx(0.05)
    assert ci[1] is None  # the same stress twice
    assert ci[2] == pytest.approx(-0.005 / math.log10(0.5) * -1 * -1)  # unloading: e rises, C_s > 0
    assert ci[2] > 0 and ci[3] is None


def test_weight_above_and_overlaps():
    z = np.array([0.1, 0.3, 0.5])
    r = np.array([0.05, 0.05, 0.05])
    w = S.weight_above(z, r, 1000.0, 0.2, 1.0)
    assert w == pytest.approx(2 * 1000.0 * 4 / 3 * math.pi * 0.05 ** 3 * 9.81)
    o = S.overlaps_over_radius([0.19, 0.099], [0.1, 0.05], [0.1, 0.05])
    assert o["mean"] == pytest.approx((0.1 + 0.02) / 2) and o["max"] == pytest.approx(0.1)


def test_the_lid_stress_over_part_of_the_footprint_counts_the_spheres_it_presses_there():
    # two spheres of r 0.01 pressed 1e-4 into a lid at z 0.1 over a unit footprint, one inside the half x < 0.5
    x, y, z, r = [0.25, 0.75], [0.5, 0.5], [0.1 - 0.01 + 1e-4] * 2, [0.01, 0.01]
    whole = S.lid_stress_over(x, y, z, r, 1e8, 0.1, ((0, 1), (0, 1)))
    half = S.lid_stress_over(x, y, z, r, 1e8, 0.1, ((0, 0.5), (0, 1)))
    assert whole == pytest.approx(2 * 1e8 * 0.01 * 1e-4) and half == pytest.approx(whole)  # half the force, half the area
    assert S.lid_stress_over(x, y, [0.05, 0.05], r, 1e8, 0.1, ((0, 1), (0, 1))) == 0.0  # none touches it

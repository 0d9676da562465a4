"""The contact law's pure functions: the head-on impact estimate against a direct integration."""
import math

import numpy as np
import pytest

from sievepack.physics import contact_tables, head_on_impact, speed_for_overlap, sphere_mass


def _sandwich_peak(m_c, m_f, k_cf, k_fs, v, dt_frac=1e-3):
    """Largest overlaps of a coarse sphere (m_c, speed v) striking a fine one (m_f) resting on a support,
    two linear springs in series, integrated with velocity Verlet until the coarse sphere rebounds."""
    x_c, x_f, v_c, v_f = 0.0, 0.0, -v, 0.0  # heights above contact; overlaps are -x_c + x_f and -x_f
    dt = dt_frac * math.pi * math.sqrt(min(m_c / k_cf, m_f / max(k_cf, k_fs)))
    peak_cf = peak_fs = 0.0
    for _ in range(10_000_000):
        d_cf, d_fs = max(x_f - x_c, 0.0), max(-x_f, 0.0)
        f_c, f_f = k_cf * d_cf, -k_cf * d_cf + k_fs * d_fs
        v_c += 0.5 * dt * f_c / m_c
        v_f += 0.5 * dt * f_f / m_f
        x_c += dt * v_c
        x_f += dt * v_f
        d_cf, d_fs = max(x_f - x_c, 0.0), max(-x_f, 0.0)
        f_c, f_f = k_cf * d_cf, -k_cf * d_cf + k_fs * d_fs
        v_c += 0.5 * dt * f_c / m_c
        v_f += 0.5 * dt * f_f / m_f
        peak_cf, peak_fs = max(peak_cf, d_cf), max(peak_fs, d_fs)
        if v_c > 0 and d_cf == 0:
            break
    return peak_cf, peak_fs


@pytest.mark.parametrize("ratio", [1.0, 2.0, 4.0, 16.0])
def test_head_on_estimate_bounds_the_integrated_sandwich_closely(ratio):
    r = np.array([0.001, 0.001 * ratio]) if ratio > 1 else np.array([0.001])
    tables = contact_tables(r, 2650.0, 1e8, 0.3, 0.2, 30.0, 0.0, 0.0)
    est = head_on_impact(r, 2650.0, tables.kn, 2.0)
    m = sphere_mass(r, 2650.0)
    k = len(r)
    cf, fs = _sandwich_peak(m[-1], m[0], tables.kn[k - 1, 0], tables.kn[0, k], 2.0, dt_frac=2e-3)
    # never below either integrated overlap, and the governing one within a few per cent
    assert est.fine_on_support >= fs / r[0] and est.coarse_on_fine >= cf / r[0]
    assert est.peak <= 1.06 * max(fs, cf) / r[0]


def test_head_on_overlap_is_scale_free_and_goes_as_speed_over_root_e():
    r = np.array([0.0002, 0.003])
    base = head_on_impact(r, 2600.0, contact_tables(r, 2600.0, 1.5e7, 0.5, 0.2, 18, 0, 0).kn, 2.0).peak
    scaled = head_on_impact(20 * r, 2600.0, contact_tables(20 * r, 2600.0, 1.5e7, 0.5, 0.2, 18, 0, 0).kn, 2.0).peak
    stiffer = head_on_impact(r, 2600.0, contact_tables(r, 2600.0, 6e7, 0.5, 0.2, 18, 0, 0).kn, 2.0).peak
    assert scaled == pytest.approx(base, rel=1e-9)
    assert stiffer == pytest.approx(base / 2, rel=1e-9)
    # (r_c / r_f)^1.5 times the equal-sphere value: 15^1.5 = 58
    mono = head_on_impact(r[:1], 2600.0, contact_tables(r[:1], 2600.0, 1.5e7, 0.5, 0.2, 18, 0, 0).kn, 2.0).peak
    assert 30 < base / mono < 58


def test_speed_for_overlap_inverts_the_estimate():
    r = np.array([0.001, 0.016])
    kn = contact_tables(r, 2600.0, 1e8, 0.5, 0.2, 18, 0, 0).kn
    est = head_on_impact(r, 2600.0, kn, 3.0)
    v = speed_for_overlap(est, 0.25)
    assert head_on_impact(r, 2600.0, kn, v).peak == pytest.approx(0.25)


def test_a_sphere_landing_on_the_floor_is_the_third_case():
    r = np.array([0.01])
    kn = contact_tables(r, 2600.0, 1.5e7, 0.5, 0.2, 18, 0, 0).kn
    est = head_on_impact(r, 2600.0, kn, 2.3)
    m = sphere_mass(r, 2600.0)[0]
    assert est.direct == pytest.approx(2.3 * math.sqrt(m / (1.5e7 * 0.01)) / 0.01)
    assert est.peak >= est.direct

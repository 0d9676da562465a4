"""Sampling per Eq. 11: range, distribution (KS bound) and the stratified mode's mass shares."""
import numpy as np
from hypothesis import assume, given, settings, strategies as st

from gsd.convert import number_fractions
from gsd.curve import TargetCurve
from gsd.sample import sample_diameters, stratified_diameters
from gsd.table import load_table

from strategies import sieve_tables

RULES = ["uniform-diameter", "uniform-mass"]


@settings(max_examples=60, deadline=None)
@given(table=sieve_tables(allow_fines=True), seed=st.integers(0, 2**31), rule=st.sampled_from(RULES + ["paper"]))
def test_diameters_stay_inside_the_tables_range(table, seed, rule):
    d = sample_diameters(table, 2000, seed, rule)
    assert d.min() >= table.d_min and d.max() <= table.d_max


@settings(max_examples=40, deadline=None)
@given(table=sieve_tables(), seed=st.integers(0, 2**31), rule=st.sampled_from(RULES))
def test_sample_cdf_within_ks_bound_of_target(table, seed, rule):
    n = 4000
    d = np.sort(sample_diameters(table, n, seed, rule))
    target = TargetCurve(table, rule).number_passing(d) / 100.0
    ecdf_hi = np.arange(1, n + 1) / n
    ecdf_lo = np.arange(0, n) / n
    ks = max(np.abs(ecdf_hi - target).max(), np.abs(ecdf_lo - target).max())
    assert ks < 2.5 / np.sqrt(n)  # two-sided KS critical value at alpha ~ 1e-5


@settings(max_examples=60, deadline=None)
@given(table=sieve_tables(), data=st.data(), seed=st.integers(0, 2**31), rule=st.sampled_from(RULES))
def test_stratified_mass_shares_within_one_particle(table, data, seed, rule):
    # Integer counts can only honour every share once each non-empty interval expects a few spheres;
    # below that a single coarse sphere outweighs a whole interval and no count can do better. So n is
    # drawn from the counts that give every interval three (drawing any n and discarding the rest
    # threw away most examples, and Hypothesis' health check failed the test now and then).
    frac = number_fractions(table, rule)
    rarest = float(frac[frac > 0].min())
    assume(rarest * 3000 >= 3)  # wider tables need more spheres than this test samples
    need = int(np.ceil(3.0 / rarest))
    n = data.draw(st.integers(need, 3000), label="n")
    d, worst = stratified_diameters(table, n, seed, rule)
    assert len(d) == n
    total = np.sum(d ** 3)
    for k, share in enumerate(table.interval_mass_fractions):
        lo, hi = table.sizes_m[k], table.sizes_m[k + 1]
        inside = d[(d >= lo) & (d <= hi)] if share > 0 else np.array([])
        achieved = np.sum(inside ** 3)
        # With the count fixed at n, moving one coarsest sphere is the smallest step the total mass
        # can take, so one such sphere is the granularity integer counts allow.
        assert abs(achieved - share * total) <= table.d_max ** 3 * 1.0000001
    assert worst >= 0


def test_same_seed_same_sample(table2_path):
    t = load_table(table2_path)
    assert np.array_equal(sample_diameters(t, 100, 7), sample_diameters(t, 100, 7))
    assert not np.array_equal(sample_diameters(t, 100, 7), sample_diameters(t, 100, 8))


def test_stratified_table2_hits_mass_shares(table2_path):
    t = load_table(table2_path)
    d, worst = stratified_diameters(t, 20000, 1)
    assert worst < 1.0  # percentage points, at 20000 spheres

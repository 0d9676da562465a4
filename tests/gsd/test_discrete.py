"""K size classes for LIGGGHTS: exact at the sieves, bounded between them, smallest K for a tolerance."""
import numpy as np
import pytest
from hypothesis import given, settings, strategies as st

from gsd.discrete import discretise, smallest_k
from gsd.errors import GsdInputError
from gsd.table import load_table

from strategies import sieve_tables


@settings(max_examples=50, deadline=None)
@given(table=sieve_tables(allow_fines=True), extra=st.integers(0, 10))
def test_exact_at_every_sieve_once_each_interval_has_a_class(table, extra):
    live = int(np.sum(table.interval_mass_fractions > 0))
    disc = discretise(table, live + extra)
    assert disc.deviation_at_sieves_pp.max() < 1e-9
    assert disc.mass_weights.sum() == pytest.approx(1) and disc.number_weights.sum() == pytest.approx(1)
    assert np.all(np.diff(disc.diameters_m) > 0)
    assert disc.diameters_m.min() >= table.d_min and disc.diameters_m.max() <= table.d_max


def test_number_and_mass_weights_agree(table2_path):
    disc = discretise(load_table(table2_path), 8)
    implied = disc.number_weights * disc.diameters_m ** 3
    assert np.allclose(implied / implied.sum(), disc.mass_weights)


def test_fewer_classes_than_intervals_reports_sieve_error(table2_path):
    disc = discretise(load_table(table2_path), 2)
    assert disc.deviation_at_sieves_pp.max() > 1


def test_tolerance_picks_the_smallest_k(table2_path):
    t = load_table(table2_path)
    disc = smallest_k(t, 5.0)
    assert disc.sup_deviation_pp <= 5.0
    assert discretise(t, disc.k - 1).sup_deviation_pp > 5.0


def test_unreachable_tolerance_is_an_error(table2_path):
    with pytest.raises(GsdInputError, match="no discretisation with at most"):
        smallest_k(load_table(table2_path), 0.01)


def test_class_count_out_of_range(table2_path):
    with pytest.raises(GsdInputError, match="size classes must be"):
        discretise(load_table(table2_path), 0)

"""Mass-to-number conversion: the paper's Table 2, and the two exact rules against closed-form integrals."""
import numpy as np
import pytest
from scipy import integrate

from gsd.convert import convert, mass_fractions, number_fractions
from gsd.table import load_table


def test_paper_rule_reproduces_table2(table2_path):
    rows = convert(load_table(table2_path), "paper")["sieves"]
    got = [r["passing_number"] for r in rows[3:6]]
    assert np.abs(np.array(got) - [82.25, 98.07, 99.86]).max() <= 0.15


@pytest.mark.parametrize("rule,density", [
    ("uniform-diameter", lambda d, lo, hi: np.ones_like(d)),
    ("uniform-mass", lambda d, lo, hi: d ** -3.0),
])
def test_exact_rules_match_closed_form_integrals(table2_path, rule, density):
    t = load_table(table2_path)
    n = number_fractions(t, rule)
    # Expected mass of each interval = n_k * E_k[d^3] with the within-interval number density integrated numerically.
    mass = []
    for k in range(len(n)):
        lo, hi = t.sizes_m[k], t.sizes_m[k + 1]
        z = integrate.quad(lambda d: density(d, lo, hi), lo, hi)[0]
        m3 = integrate.quad(lambda d: d ** 3 * density(d, lo, hi), lo, hi)[0] / z
        mass.append(n[k] * m3)
    mass = np.array(mass) / np.sum(mass)
    assert np.allclose(mass, t.interval_mass_fractions, atol=1e-10)


@pytest.mark.parametrize("rule", ["paper", "uniform-diameter", "uniform-mass"])
def test_number_to_mass_is_the_inverse(table2_path, rule):
    t = load_table(table2_path)
    assert np.allclose(mass_fractions(t.sizes_m, number_fractions(t, rule), rule), t.interval_mass_fractions)

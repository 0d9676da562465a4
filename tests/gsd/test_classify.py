"""USCS and AASHTO from the grading: every boundary of the rules on both sides, and the repository's tables."""
import numpy as np
import pytest

from gsd.classify import Grading, aashto, classify, passing_at, table_grading, uscs
from gsd.table import load_table
from conftest import REPO


def g(p200=0.0, p4=100.0, cu=7.0, cc=1.5, p40=20.0, p10=60.0):
    return Grading(p200=p200, p40=p40, p10=p10, p4=p4, cu=cu, cc=cc)


@pytest.mark.parametrize("grading, symbol", [
    # fines: under 5 clean, 5 to 12 dual, over 12 silty or clayey, 50 or more fine-grained
    (g(p200=4.99), "SW"), (g(p200=5.0), "SW-SM or SW-SC"), (g(p200=12.0), "SW-SM or SW-SC"),
    (g(p200=12.01), "SM or SC"), (g(p200=49.99), "SM or SC"), (g(p200=50.0), None),
    # gravel when more than half the coarse fraction is retained on No. 4 (here fines 0: p4 < 50)
    (g(p4=50.0, cu=7), "SW"), (g(p4=49.99, cu=7), "GW"),
    # with fines, half of the coarse fraction: 10 % fines, p4 = 55 -> gravel 45 = sand 45: sand
    (g(p200=4.0, p4=52.0), "SW"), (g(p200=4.0, p4=51.99), "GW"),
    # Cu: 4 for gravel, 6 for sand
    (g(p4=20, cu=3.99), "GP"), (g(p4=20, cu=4.0), "GW"), (g(cu=5.99), "SP"), (g(cu=6.0), "SW"),
    # Cc within 1..3 inclusive
    (g(cc=0.99), "SP"), (g(cc=1.0), "SW"), (g(cc=3.0), "SW"), (g(cc=3.01), "SP"),
    (g(p200=8.0, cc=3.01), "SP-SM or SP-SC"),
])
def test_uscs_boundaries(grading, symbol):
    assert uscs(grading)["symbol"] == symbol


def test_uscs_names_and_what_is_missing():
    assert uscs(g(p4=85.0))["name"] == "well-graded sand with gravel"      # gravel 15 %
    assert uscs(g(p4=85.01))["name"] == "well-graded sand"                 # gravel 14.99 %
    assert uscs(g(p4=30.0, cu=3))["name"] == "poorly-graded gravel with sand"  # sand 30 %
    assert "Atterberg" in uscs(g(p200=60))["needs"]
    assert "plasticity" in uscs(g(p200=20))["needs"]
    assert uscs(g(cu=None, cc=None))["symbol"] is None and "Cu and Cc" in uscs(g(cu=None, cc=None))["needs"]
    assert uscs(Grading(None, None, None, None, 5, 1.2))["symbol"] is None


@pytest.mark.parametrize("grading, group", [
    (g(p10=50.0, p40=30.0, p200=15.0), "A-1-a"), (g(p10=50.01, p40=30.0, p200=15.0), "A-1-b"),
    (g(p10=40.0, p40=30.01, p200=15.0), "A-1-b"), (g(p10=40.0, p40=30.0, p200=15.01), "A-1-b"),
    (g(p10=80.0, p40=50.0, p200=25.0), "A-1-b"), (g(p10=80.0, p40=50.01, p200=10.0), "A-3"),
    (g(p10=80.0, p40=40.0, p200=25.01), "A-2"), (g(p10=90.0, p40=70.0, p200=10.0), "A-3"),
    (g(p10=90.0, p40=70.0, p200=10.01), "A-2"), (g(p10=90.0, p40=70.0, p200=35.0), "A-2"),
    (g(p10=90.0, p40=70.0, p200=35.01), "A-4 to A-7"),
])
def test_aashto_boundaries(grading, group):
    out = aashto(grading)
    assert out["group"] == group and out["needs"]  # grading alone never settles the plasticity


def test_passing_between_and_beyond_the_sieves():
    sizes, passing = [0.3e-3, 0.6e-3, 4.75e-3], [0.0, 20.0, 100.0]
    assert passing_at(sizes, passing, 0.075e-3) == 0.0  # nothing passes the finest sieve
    assert passing_at(sizes, [5.0, 20.0, 100.0], 0.075e-3) is None  # some does: unknown below it
    assert passing_at(sizes, passing, 10e-3) == 100.0
    assert passing_at(sizes, passing, (0.3e-3 * 0.6e-3) ** 0.5) == pytest.approx(10.0)  # semi-log


@pytest.mark.parametrize("name, symbol, group", [
    # Table 2: Cu 3.7; well-graded: Cu 5.7, just short of SW's 6; gap-graded: Cc 0.30; the wide sand: Cu 7.4, Cc 1.3
    ("table2", "SP", "A-1-b"), ("well-graded", "SP", "A-1-a"), ("gap-graded", "SP", "A-1-a"),
    ("well-graded-wide", "SW", "A-1-a"),
])
def test_the_repository_tables(name, symbol, group):
    out = classify(table_grading(load_table(REPO / "data" / f"{name}.csv")))
    assert out["uscs"]["symbol"] == symbol and out["aashto"]["group"] == group


def test_a_specimen_with_the_tables_counts_gets_the_tables_class():
    from gsd.classify import specimen_grading
    from gsd.discrete import smallest_k

    table = load_table(REPO / "data" / "well-graded-wide.csv")
    disc = smallest_k(table, 5.0)
    counts = disc.counts(20000)
    d = np.repeat(2 * disc.radii_m, counts)
    assert classify(specimen_grading(d, table))["uscs"]["symbol"] == "SW"
    assert classify(specimen_grading(d, table))["aashto"]["group"] == "A-1-a"

"""The sieve-table loader: units, designations, and one test per bad-input rule."""
import numpy as np
import pytest

from gsd.errors import GsdInputError
from gsd.table import load_table, table_from_rows


def test_table2_loads_in_metres(table2_path):
    t = load_table(table2_path)
    assert t.sizes_m[0] == pytest.approx(0.0029 * 0.0254)
    assert t.sizes_m[-1] == pytest.approx(0.185 * 0.0254)
    assert list(t.passing_mass) == [0, 0, 0, 20, 50, 80, 100]
    assert t.labels[-1] == "#4" and t.fines_percent == 0


@pytest.mark.parametrize("header,factor", [("size_mm", 1e-3), ("size_m", 1.0), ("size_in", 0.0254), ("diameter_mm", 1e-3)])
def test_units_from_header(write_csv, header, factor):
    t = load_table(write_csv(f"{header},passing\n0.2,100\n0.1,40\n0.05,0\n"))
    assert np.allclose(t.sizes_m, np.array([0.05, 0.1, 0.2]) * factor)


def test_units_from_option(write_csv):
    t = load_table(write_csv("size,passing\n2,100\n1,0\n"), units="mm")
    assert np.allclose(t.sizes_m, [1e-3, 2e-3])


def test_plain_size_without_units_is_refused(write_csv):
    with pytest.raises(GsdInputError, match="no unit"):
        load_table(write_csv("size,passing\n2,100\n1,0\n"))


def test_designations_map_to_astm_e11(write_csv):
    t = load_table(write_csv("sieve,passing\n3/8in,100\n#4,80\nNo. 10,40\n#200,0\n"))
    assert np.allclose(t.sizes_m, [0.075e-3, 2.00e-3, 4.75e-3, 9.5e-3])


def test_unknown_designation(write_csv):
    p = write_csv("sieve,passing\n#4,100\n#9,0\n")
    with pytest.raises(GsdInputError, match=r"line 3: .*'#9' is not a known ASTM E11 sieve"):
        load_table(p)


def test_non_numeric_cell_names_file_line_and_column(write_csv):
    p = write_csv("size_mm,passing\n2,100\n1,abc\n")
    with pytest.raises(GsdInputError) as e:
        load_table(p)
    msg = str(e.value)
    assert str(p) in msg and "line 3" in msg and "'passing'" in msg and "'abc' is not a number" in msg


def test_duplicate_sizes(write_csv):
    with pytest.raises(GsdInputError, match=r"line 3: duplicate size"):
        load_table(write_csv("size_mm,passing\n2,100\n2,50\n1,0\n"))


def test_passing_decreasing_with_size(write_csv):
    with pytest.raises(GsdInputError, match=r"must not decrease as size grows"):
        load_table(write_csv("size_mm,passing\n4,100\n2,30\n1,60\n"))


@pytest.mark.parametrize("value", ["-1", "100.5"])
def test_passing_outside_0_100(write_csv, value):
    with pytest.raises(GsdInputError, match=r"line 3: .*outside 0-100"):
        load_table(write_csv(f"size_mm,passing\n4,100\n2,{value}\n1,0\n"))


def test_negative_size(write_csv):
    with pytest.raises(GsdInputError, match=r"line 3: size must be positive"):
        load_table(write_csv("size_mm,passing\n4,100\n-2,50\n"))


@pytest.mark.parametrize("body", ["4,100\n", "4,100\n2,100\n"])
def test_fewer_than_two_sieves_with_an_interval(write_csv, body):
    with pytest.raises(GsdInputError, match="at least two sieves bounding a non-empty interval"):
        load_table(write_csv("size_mm,passing\n" + body))


def test_coarsest_below_100_is_refused_and_normalize_offered(write_csv):
    p = write_csv("size_mm,passing\n4,90\n2,45\n1,0\n")
    with pytest.raises(GsdInputError, match=r"passes 90 %, not 100 %.*--normalize"):
        load_table(p)
    t = load_table(p, normalize=True)
    assert list(t.passing_mass) == [0, 50, 100]
    assert any("normalized" in w for w in t.warnings)


def test_fines_are_reported_not_dropped(write_csv):
    t = load_table(write_csv("size_mm,passing\n4,100\n2,50\n1,12\n"))
    assert t.fines_percent == 12
    assert any("12 % of the mass passes the finest sieve" in w for w in t.warnings)
    assert np.allclose(t.interval_mass_fractions, [38 / 88, 50 / 88])


def test_ragged_row(write_csv):
    with pytest.raises(GsdInputError, match=r"line 2: 3 cells but the header has 2"):
        load_table(write_csv("size_mm,passing\n4,100,7\n"))


def test_missing_file(tmp_path):
    with pytest.raises(GsdInputError, match="no such sieve-table file"):
        load_table(tmp_path / "nope.csv")


def test_inline_rows_use_the_same_rules():
    t = table_from_rows([{"sieve": "#4", "passing": 100}, {"size_mm": 1.0, "passing": 0}], "scene.toml [gsd] rows")
    assert np.allclose(t.sizes_m, [1e-3, 4.75e-3])
    with pytest.raises(GsdInputError, match=r"scene.toml \[gsd\] rows: row 2: .*outside 0-100"):
        table_from_rows([[4.0, 100], [2.0, 140]], "scene.toml [gsd] rows", units="mm")


@pytest.mark.parametrize("cell", ["5_0", "５０", "٥٠", "inf", "nan", "1e5e3", "0x10"])
def test_numbers_are_plain_ascii_decimals(write_csv, cell):
    with pytest.raises(GsdInputError, match="line 3: column 'passing' value .* is not a number"):
        load_table(write_csv(f"size_mm,passing\n2,100\n1,{cell}\n0.5,0\n"))


@pytest.mark.parametrize("text, message", [
    ("size_mm,size_in,passing\n2,0.08,100\n1,0.04,0\n", "2 size columns"),
    ("size_mm,passing,percent_passing\n2,100,100\n1,0,0\n", "2 percent-passing columns"),
    ("size_m,passing\n4750,100\n75,0\n", "size 4750 m is outside 1e-07-1 m"),
    ("size_mm,passing\n1e300,100\n1e-300,0\n", "is outside 1e-07-1 m"),
])
def test_contradictory_or_implausible_columns_are_refused(write_csv, text, message):
    with pytest.raises(GsdInputError, match=message):
        load_table(write_csv(text))


def test_files_that_are_not_tables_are_refused_at_once(tmp_path, write_csv):
    import os

    with pytest.raises(GsdInputError, match="not a regular file"):
        load_table("/dev/zero")
    fifo = tmp_path / "pipe.csv"
    os.mkfifo(fifo)
    with pytest.raises(GsdInputError, match="not a regular file"):
        load_table(fifo)
    with pytest.raises(GsdInputError, match="not a usable file name"):
        load_table("data/table2\x00.csv")
    with pytest.raises(GsdInputError, match="not a readable CSV"):
        load_table(write_csv("size_mm,passing\n" + "2," + "1" * 200_000 + "\n1,0\n"))


def test_a_table_longer_than_any_sieve_stack_is_refused_and_the_longest_allowed_works(write_csv):
    from gsd.discrete import smallest_k
    from gsd.sample import stratified_counts

    sizes = np.geomspace(0.075, 4.75, 201)
    rows = lambda s, p: "size_mm,passing\n" + "\n".join(f"{a:.6f},{b:.4f}" for a, b in zip(s, p)) + "\n"  # noqa: E731
    with pytest.raises(GsdInputError, match="201 rows; a sieve analysis has at most 200 sieves"):
        load_table(write_csv(rows(sizes, np.linspace(0, 100, 201))))
    t = load_table(write_csv(rows(sizes[:200], np.linspace(0, 100, 200)), "long.csv"))
    assert stratified_counts(t, 3000).sum() == 3000 and smallest_k(t, 5.0).k <= 40


def test_a_column_named_twice_is_refused(tmp_path):
    from gsd.errors import GsdInputError
    from gsd.table import load_table

    p = tmp_path / "t.csv"
    p.write_text("size_mm,size_mm,passing\n0.3,0.6,0\n4.75,4.75,100\n")
    with pytest.raises(GsdInputError, match=r"line 1: column 'size_mm' appears 2 times"):
        load_table(p)

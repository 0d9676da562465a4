"""The arrivals the density controls use: the gentlest, the scene's and the hardest the impact check accepts."""
from conftest import REPO
from sievepack import arrival
from sievepack.scene import load_scene
from sievepack.target import cell_overrides

DEMO = REPO / "scenes" / "table2-demo.toml"


def test_the_hardest_arrival_of_the_paper_base_case_is_its_own_4_m_drop():
    cell = cell_overrides(load_scene(None))
    assert arrival.hardest(None, cell) == ["insertion.release=fixed", "insertion.drop_height=4"]


def test_where_no_fixed_drop_is_accepted_the_hardest_is_the_widest_gap_the_impact_check_accepts():
    # Table 2 x20 at E 150 MPa: a 95 mm grain falling any fixed drop onto the cell squeezes a 6 mm one too far
    cell = cell_overrides(load_scene(DEMO))
    sets = arrival.hardest(DEMO, cell)
    assert sets[0] == "insertion.release=above_bed"
    gap = float(sets[1].split("=")[1])
    assert gap > 0 and arrival.accepted(DEMO, cell + sets)
    assert not arrival.accepted(DEMO, cell + ["insertion.release=above_bed", f"insertion.gap={gap * 1.05:g}"])
    levels = arrival.gap_levels(DEMO, cell)
    assert levels[0] == 0 and levels[-1] == gap and levels == sorted(levels) and len(levels) == 3


def test_the_arrival_keys_a_scene_gives_are_told_from_its_defaults():
    assert arrival.given_by_scene(load_scene(DEMO)) == ["insertion.release", "insertion.gap"]
    assert arrival.given_by_scene(load_scene(None, ["insertion.drop_height=2"])) == ["insertion.drop_height"]
    assert arrival.given_by_scene(load_scene(None, ["insertion.batch_percent=5"])) == []
    assert arrival.describe(load_scene(DEMO)) == "released on the bed's top, gap 0 m"
    assert arrival.describe(load_scene(None)) == "fixed release from 4 m"

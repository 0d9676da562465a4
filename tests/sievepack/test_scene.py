"""Scene files: the paper's defaults, overrides, and a clear error naming the key for every bad value."""
import pytest

from sievepack.errors import SievepackError
from sievepack.scene import REPO, load_scene


def scene_file(tmp_path, text, name="s.toml"):
    p = tmp_path / name
    p.write_text(text)
    return p


def test_defaults_are_the_papers_base_case():
    s = load_scene(None)
    assert (s["box"]["width"], s["box"]["depth"]) == (1.0, 0.3)
    assert s["particles"]["count"] == 5000
    m = s["material"]
    assert (m["density"], m["youngs_modulus"], m["poisson"], m["friction_deg"]) == (2600, 15e6, 0.5, 18)
    assert (m["wall_poisson"], m["wall_friction_deg"], m["damping"]) == (0.2, 0, 0.2)
    i = s["insertion"]
    assert (i["batch_percent"], i["interval_steps"], i["drop_height"]) == (2, 5000, 4.0)
    assert s["stop"]["stability_ratio"] == 0.01


def test_set_overrides_any_key():
    s = load_scene(None, ["insertion.batch_percent=20", "box.sides=periodic", "material.friction_deg=30"])
    assert s["insertion"]["batch_percent"] == 20.0 and s["box"]["sides"] == "periodic"
    assert s["material"]["friction_deg"] == 30.0


@pytest.mark.parametrize("override,message", [
    ("material.frictoin_deg=10", r"unknown key material\.frictoin_deg"),
    ("materials.density=10", r"unknown section \[materials\]"),
    ("material.poisson=0.7", r"material\.poisson: must be within \[0, 0\.5\]"),
    ("material.friction_deg=-3", r"material\.friction_deg: must be within \[0, 90\)"),
    ("gsd.radius=-0.01", r"gsd\.radius: must be within 1e-08\.\.10"),
    ("particles.count=12.5", r"particles\.count: expected a whole number"),
    ("box.sides=open", r"box\.sides: must be one of walls, periodic"),
    ("contact.model=hertz", r"contact\.model: must be one of"),
    ("insertion.batch_percent=0", r"insertion\.batch_percent: must be in \(0, 100\]"),
    ("nonsense", r"expected SECTION\.KEY=VALUE"),
])
def test_bad_override_names_the_key(override, message):
    with pytest.raises(SievepackError, match=message):
        load_scene(None, [override])


def test_wrong_units_in_a_file(tmp_path):
    p = scene_file(tmp_path, '[material]\nfriction_deg = "18 deg"\n')
    with pytest.raises(SievepackError, match=r"s\.toml: material\.friction_deg: expected a number in SI units"):
        load_scene(p)


def test_unknown_key_in_a_file(tmp_path):
    p = scene_file(tmp_path, "[box]\nwidht = 1.0\n")
    with pytest.raises(SievepackError, match=r"unknown key box\.widht"):
        load_scene(p)


def test_invalid_toml(tmp_path):
    with pytest.raises(SievepackError, match="not valid TOML"):
        load_scene(scene_file(tmp_path, "[box\nwidth = 1"))


def test_two_distributions_refused(tmp_path):
    with pytest.raises(SievepackError, match="one size distribution"):
        load_scene(None, ["gsd.radius=0.01", "gsd.mix_radii=[0.01, 0.02]", "gsd.mix_number_fractions=[0.5, 0.5]"])


def test_mix_fractions_must_sum_to_one():
    with pytest.raises(SievepackError, match="sum to 1"):
        load_scene(None, ["gsd.mix_radii=[0.01, 0.02]", "gsd.mix_number_fractions=[0.5, 0.6]"])


def test_inline_table_rows(tmp_path):
    from sievepack.sizes import size_classes
    p = scene_file(tmp_path, '[gsd]\nunits = "mm"\nrows = [[10.0, 100], [5.0, 40], [2.0, 0]]\nclasses = 4\n')
    classes = size_classes(load_scene(p))
    assert classes.k == 4 and classes.radii.max() <= 5e-3 and classes.radii.min() >= 1e-3


def test_inline_table_errors_name_the_scene_and_row(tmp_path):
    from gsd.errors import GsdInputError
    from sievepack.sizes import size_classes
    p = scene_file(tmp_path, '[gsd]\nunits = "mm"\nrows = [[10.0, 100], [5.0, 120]]\n')
    with pytest.raises(GsdInputError, match=r"s\.toml: gsd\.rows: row 2: .*outside 0-100"):
        size_classes(load_scene(p))


@pytest.mark.parametrize("override, message", [
    ("material.density=1e300", r"material\.density: must be within 1\.\.100000"),
    ("stop.max_steps=1e30", r"stop\.max_steps: must be within 1\.\.1e\+10"),
    ("particles.count=100000000", r"particles\.count: must be within 1\.\.1e\+07"),
])
def test_values_no_physical_scene_has_are_refused(override, message):
    with pytest.raises(SievepackError, match=message):
        load_scene(REPO / "scenes" / "small.toml", [override])


def test_a_name_with_a_trailing_newline_is_refused(tmp_path):
    scene = tmp_path / "s.toml"
    scene.write_text('[scene]\nname = "evil\\n"\n')
    with pytest.raises(SievepackError, match=r"scene\.name: must be 1-64 letters"):
        load_scene(scene)


def test_a_scene_path_cannot_turn_the_deck_into_a_comment(tmp_path):
    from sievepack.deck import render_deck
    from sievepack.plan import deck_plan

    odd = tmp_path / 'x"""y&.toml'
    odd.write_text((REPO / "scenes" / "small.toml").read_text())
    deck = render_deck(deck_plan(load_scene(odd)))
    assert '"""' not in deck and not any(line.rstrip().endswith("&") for line in deck.splitlines()
                                          if line.lstrip().startswith("#"))

"""Rendered decks: golden files, only the effects a scene calls for, checks before the solver starts."""
import math
import os
import re
from pathlib import Path

import numpy as np
import pytest

from postproc.logparse import parse_log
from sievepack.deck import render_deck, render_scene
from sievepack.runner import run_scene
from sievepack.plan import deck_plan
from sievepack.errors import SievepackError
from sievepack.scene import REPO, load_scene

GOLDEN = Path(__file__).resolve().parents[1] / "golden"
SCENES = {
    "small": (REPO / "scenes" / "small.toml", []),
    "small-periodic": (REPO / "scenes" / "small.toml", ["box.sides=periodic"]),
    "small-frictionless": (REPO / "scenes" / "small.toml", ["material.friction_deg=0"]),
    "table2-demo": (REPO / "scenes" / "table2-demo.toml", []),
    "base": (None, []),
    # LIGGGHTS stays first-class: its decks are reviewed as the default engine's are
    "small-liggghts": (REPO / "scenes" / "small.toml", ["engine.name=liggghts"]),
    "small-periodic-liggghts": (REPO / "scenes" / "small.toml", ["box.sides=periodic", "engine.name=liggghts"]),
    "table2-demo-liggghts": (REPO / "scenes" / "table2-demo.toml", ["engine.name=liggghts"]),
    "base-liggghts": (None, ["engine.name=liggghts"]),
}


def deck_of(name, extra=()):
    path, overrides = SCENES[name]
    return render_deck(deck_plan(load_scene(path, overrides + list(extra))))


@pytest.mark.parametrize("name", sorted(SCENES))
def test_golden_deck(name):
    """The rendered deck is the reviewed one. Regenerate with SIEVEPACK_UPDATE_GOLDEN=1 and read the diff."""
    text = deck_of(name)
    golden = GOLDEN / f"{name}.deposit"
    if os.environ.get("SIEVEPACK_UPDATE_GOLDEN"):
        golden.write_text(text)
    assert golden.exists(), f"no golden file {golden}; run with SIEVEPACK_UPDATE_GOLDEN=1"
    assert text == golden.read_text()


def commands(text):
    return [ln for ln in text.splitlines() if ln.strip() and not ln.lstrip().startswith("#")]


def test_periodic_deck_has_no_side_walls():
    for suffix in ("", "-liggghts"):
        walled, periodic = deck_of("small" + suffix), deck_of("small-periodic" + suffix)
        if suffix:  # LIGGGHTS: primitive planes
            for axis in ("xplane", "yplane"):
                assert any(axis in c for c in commands(walled))
        else:  # LAMMPS: the faces of one block region, the footprint's own
            assert any(re.match(r"region\s+walls block 0 0\.2 0 0\.2 0 \S+ side in units box", c) for c in commands(walled))
            assert any("wall/gran/region" in c for c in commands(walled))
        assert not any("xplane" in c or "yplane" in c or "wall/gran/region" in c for c in commands(periodic))
        assert any(c.startswith("boundary") and "p p" in c for c in commands(periodic))


def test_rotation_only_with_friction():
    assert any(re.match(r"fix\s+integrate all nve/sphere$", c) for c in commands(deck_of("small")))
    assert any(re.match(r"fix\s+integrate all nve$", c) for c in commands(deck_of("small-frictionless")))


def test_no_unrequested_physics_or_per_step_output():
    for name in SCENES:
        cmds = commands(deck_of(name))
        assert not any("cohesion" in c or "rolling_friction" in c for c in cmds)
        assert not any(re.match(r"dump\s", c) and "${final_step}" not in c for c in cmds)


def test_graded_soil_gets_one_type_per_class_and_in_liggghts_a_wall_type(tmp_path):
    plan = deck_plan(load_scene(*SCENES["table2-demo"]))
    text = render_deck(plan)
    assert f"create_box      {plan['k']} domain" in text  # LAMMPS' walls are fixes per class, no type of their own
    assert f"create_box      {plan['k'] + 1} domain" in deck_of("table2-demo-liggghts")
    assert not any("insert/" in c or "particledistribution" in c for c in commands(text))  # no insertion by chance
    out = render_scene(*SCENES["table2-demo"], tmp_path / "d")
    created = [ln.split()[1] for f in sorted((out / "batches").glob("batch_*.lmp"))
               for ln in f.read_text().splitlines() if ln.startswith("create_atoms")]
    assert np.bincount(np.array(created, int), minlength=plan["k"] + 1)[1:].tolist() == plan["grading"]["class_counts"]


def test_every_class_is_in_every_batch_in_proportion():
    plan = deck_plan(load_scene(*SCENES["table2-demo"]))
    per = np.array(plan["grading"]["batch_class_counts"])
    counts = np.array(plan["grading"]["class_counts"])
    assert np.all(counts >= 1) and counts.sum() == plan["n"]
    done = np.cumsum(per.sum(axis=1))
    assert np.abs(np.cumsum(per, axis=0) - np.outer(done / plan["n"], counts)).max() < 1.5


def test_local_damping_is_native_in_lammps_and_an_extra_force_in_liggghts():
    lig, lmp = commands(deck_of("small-liggghts")), commands(deck_of("small"))
    assert any(re.match(r"fix\s+local_damping all addforce v_dfx v_dfy v_dfz$", c) for c in lig)
    assert any(re.match(r"fix\s+local_damping all damping/cundall 0.2 0.2$", c) for c in lmp)
    # the damping fix must come after gravity and the walls, so it sees the whole force
    names = [c.split()[1] for c in lmp if c.startswith("fix")]
    assert names.index("local_damping") > max(names.index("gravity"), *(i for i, n in enumerate(names) if n.startswith("w_")))
    # no contact dashpot besides local damping: gamma_n = gamma_t = 0 on the one-law style, gamma_n = 0 per class pair
    style = next(c.split() for c in lmp if c.startswith("pair_style"))
    assert style[1] == "gran/hooke/history" and style[4:6] == ["0", "0"]
    graded = [c for c in commands(deck_of("table2-demo")) if c.startswith("pair_coeff")]
    assert len(graded) > 1 and all(c.split()[5] == "0" for c in graded)


def test_the_pair_style_is_the_cheapest_that_carries_the_law():
    """One law for every pair (mono): gran/hooke/history; per-pair stiffness (graded): granular; granular on request."""
    def style(name, sets=()):
        return next(c.split()[1] for c in commands(deck_of(name, list(sets))) if c.startswith("pair_style"))

    assert style("small") == "gran/hooke/history" and style("base") == "gran/hooke/history"
    assert style("table2-demo") == "granular"
    assert style("small", ["engine.pair_style=granular"]) == "granular"


def test_graded_beds_get_size_aware_neighbour_lists_on_lammps_alone():
    def neighbour(name):
        cmds = commands(deck_of(name))
        return next(c.split()[2] for c in cmds if c.startswith("neighbor")), any("mode multi" in c for c in cmds)

    assert neighbour("table2-demo") == ("multi", True)  # radius ratio 11.7: bins sized for the coarsest pair hold many fines
    assert neighbour("small") == ("bin", False)  # mono: one collection, the same method
    assert neighbour("table2-demo-liggghts") == ("bin", False)  # LIGGGHTS 3.8 predates the polydisperse lists


def test_unsafe_time_step_refused_with_the_safe_value():
    plan = deck_plan(load_scene(*SCENES["small"]))
    with pytest.raises(SievepackError, match=r"time\.dt = .* above the safe bound ([0-9.e-]+) s"):
        deck_plan(load_scene(SCENES["small"][0], [f"time.dt={plan['safe_dt'] * 2}"]))
    forced = deck_plan(load_scene(SCENES["small"][0], [f"time.dt={plan['safe_dt'] * 2}", "time.force=true"]))
    assert forced["dt"] == pytest.approx(plan["safe_dt"] * 2)


def test_default_time_step_is_a_fraction_of_the_critical_step():
    plan = deck_plan(load_scene(None))
    ts = plan["time_scales"]
    assert plan["dt"] == pytest.approx(0.1 * min(ts["rayleigh_s"], ts["hertz_s"], ts["spring_s"]))


@pytest.mark.parametrize("override,message", [
    ("box.width=0.05", r"box\.width = 0\.05 m is narrower than 4 largest diameters"),
    ("box.height=0.31", r"insertion region reaches z = .* above box\.height"),
    ("insertion.drop_height=0.02", r"insertion\.drop_height = 0\.02 m is below the top of the expected bed"),
    ("stop.max_steps=1000", r"stop\.max_steps = 1000 is used up"),
])
def test_impossible_scenes_name_the_key(override, message):
    with pytest.raises(SievepackError, match=message):
        deck_plan(load_scene(SCENES["small"][0], [override]))


def test_scene_values_cannot_smuggle_commands(tmp_path):
    bad = tmp_path / "x\nshell touch pwned\n.toml"
    bad.write_text('[scene]\nname = "ok"\n[box]\nwidth = 0.2\ndepth = 0.2\n[gsd]\nradius = 0.01\n'
                   '[particles]\ncount = 300\n[insertion]\ndrop_height = 0.3\n')
    text = render_deck(deck_plan(load_scene(bad)))
    assert not any(c.startswith("shell") for c in commands(text))
    for override in ['scene.name="a\nshell touch pwned"', 'contact.model="hooke/stiffness\nshell ls"',
                     'box.sides="walls shell ls"']:
        with pytest.raises(SievepackError):
            load_scene(bad, [override])


def test_render_refuses_a_non_empty_directory(tmp_path):
    out = render_scene(SCENES["small"][0], [], tmp_path / "d")
    assert (out / "in.deposit").exists() and (out / "scene.resolved.toml").exists()
    with pytest.raises(SievepackError, match="exists and is not empty"):
        render_scene(SCENES["small"][0], [], tmp_path / "d")


def test_a_violent_impact_is_refused_before_anything_is_written_naming_each_fix(tmp_path):
    import time

    from sievepack.runner import run_scene

    t0 = time.perf_counter()
    with pytest.raises(SievepackError) as exc:
        run_scene(REPO / "scenes" / "table2-real.toml", [], out=tmp_path / "r", progress=False, plots=False)
    assert time.perf_counter() - t0 < 1.0  # refused from the scene alone, no solver started
    msg = str(exc.value)
    assert "above insertion.impact_limit = 0.6" in msg and "\n" not in msg
    for key in ("material.youngs_modulus >=", "insertion.drop_height", "insertion.release = 'above_bed' with "
                "insertion.gap <=", "gsd.scale: no value does"):
        assert key in msg
    assert not (tmp_path / "r").exists()
    with pytest.raises(SievepackError, match="impact_limit"):
        render_scene(REPO / "scenes" / "table2-real.toml", [], tmp_path / "d")
    assert not (tmp_path / "d").exists()


def test_the_fixes_the_refusal_names_are_enough():
    def refusal(extra):
        with pytest.raises(SievepackError) as exc:
            deck_plan(load_scene(REPO / "scenes" / "table2-real.toml", extra))
        return str(exc.value)

    msg = refusal([])
    e_needed = float(re.search(r"material\.youngs_modulus >= ([0-9.e+]+) Pa", msg).group(1))
    gap = float(re.search(r"insertion\.gap <= ([0-9.e+-]+) m", msg).group(1))
    for fix in ([f"material.youngs_modulus={e_needed * 1.01}", "stop.max_steps=100000000"],
                ["insertion.release=above_bed", f"insertion.gap={gap * 0.99}"]):
        plan = deck_plan(load_scene(REPO / "scenes" / "table2-real.toml", fix))
        assert plan["impact"]["peak_over_r_fine"] <= plan["impact"]["limit"]


def test_above_bed_release_starts_each_batch_over_the_bed_in_both_engines(tmp_path):
    for engine in ("liggghts", "lammps"):
        out = render_scene(REPO / "scenes" / "hard-graded.toml", [f"engine.name={engine}", "insertion.gap=0.01"],
                           tmp_path / engine)
        deck = (out / "in.deposit").read_text()
        assert "variable        ztop equal $((count(all)>0)*(bound(all,zmax)+" in deck
        # frozen once nothing is above the tallest bed the domain holds: until then the batch waits
        plan = deck_plan(load_scene(REPO / "scenes" / "hard-graded.toml", [f"engine.name={engine}", "insertion.gap=0.01"]))
        cap = "%.10g" % plan["ins"]["zbase_cap"]
        assert f'if              "${{ztop}} >= {cap} && ${{waits}} < 16" then' in deck
        assert deck.index("label           release_wait") < deck.index("variable        zbase equal ${ztop}")
        assert deck.index("variable        zbase") < deck.index("include         batches/batch_${batch}.lmp")
        batch = (out / "batches" / "batch_2.lmp").read_text()
        lines = [ln for ln in batch.splitlines() if ln.startswith("create_atoms")]
        assert lines and all(" $(v_zbase+" in ln for ln in lines)
        z = [float(re.search(r"\$\(v_zbase\+([0-9.e+-]+)\)", ln).group(1)) for ln in lines]
        plan = deck_plan(load_scene(REPO / "scenes" / "hard-graded.toml", ["insertion.gap=0.01"]))
        assert plan["ins"]["zlo"] == 0.01 and min(z) >= 0.01
        # the domain holds the final bed, one region and the throw room above it, not a fixed drop height
        assert plan["box"]["height"] < 1.0


STREAM = ["particles.count=300", "box.width=0.2", "box.depth=0.2", "gsd.radius=0.01", "insertion.release=above_bed",
          "insertion.gap=0.3", "insertion.interval_s=0.05", "insertion.batch_percent=10"]


@pytest.mark.solver
@pytest.mark.parametrize("engine", ["lammps", "liggghts"])
def test_batches_faster_than_they_land_are_released_over_the_bed_not_over_the_last_batch(engine, tmp_path):
    # The paper's stream (5000 steps from 4 m): the batch released before is still falling at the next
    # release, so the bed's top is that of the slow spheres; the highest sphere would be that batch.
    plan = deck_plan(load_scene(None, STREAM))
    assert plan["ins"]["bed_speed"] == pytest.approx(0.5 * plan["fall_accel"] * plan["interval_steps"] * plan["dt"])
    assert deck_plan(load_scene(None, STREAM[:-2]))["ins"]["bed_speed"] is None  # each batch lands first: as before
    m = run_scene(None, STREAM + [f"engine.name={engine}"], out=tmp_path / "r", progress=False, plots=False)
    assert m["stable"] and m["n_particles"] == 300
    log = parse_log((tmp_path / "r" / "stdout.txt").read_text())
    thermo = [ln.split() for ln in (tmp_path / "r" / "stdout.txt").read_text().splitlines()
              if ln.startswith("SIEVEPACK BATCH") or (len(ln.split()) == 7 and ln.split()[0].isdigit())]
    # the bed's top as the next release reads it: the last line of each batch's run
    bed_tops = [float(prev[-1]) for prev, ln in zip(thermo, thermo[1:]) if ln[0] == "SIEVEPACK"]
    final_top = m["floor_z_m"] + m["h_ave_m"]
    # each within the bed the run ends with (the batch then in flight is 0.3 m above it; a sphere thrown up
    # from a rough top may read as it, at most a diameter or two over the mean height), and rising with it
    assert log.batches_done == 10 and len(bed_tops) == 10
    assert max(bed_tops) < final_top + 4 * 0.01 and bed_tops[-1] > bed_tops[0]
    # and no batch starts inside one still falling: where they come this fast they stack in the air, each
    # region over the last, until the stack reaches the tallest bed the domain holds; then the next waits
    # for it to fall (before the wait, that batch was made at the cap, inside the one before)
    text = (tmp_path / "r" / "stdout.txt").read_text()
    events = re.findall(r"SIEVEPACK (?:RELEASE (\d+) BED \S+ REGION (\S+)|WAIT batch (\d+))", text)
    regions = {int(b): float(z) for b, z, _ in events if b}
    waited = {int(w) for _, _, w in events if w}
    assert sorted(regions) == list(range(1, 11)) and waited and m["release_waits"] >= len(waited)
    assert all(regions[b] >= regions[b - 1] - 1e-9 or b in waited for b in range(2, 11))


@pytest.mark.solver
def test_the_papers_stream_from_4_m_falls_4_m_onto_the_bed(tmp_path):
    # 5000 steps apart from 4 m, a batch has cleared its region by the next: each starts 4 m over the bed
    sets = ["particles.count=1000", "insertion.release=above_bed", "insertion.gap=4.0",
            "insertion.interval_s=0.45791161", "insertion.batch_percent=10", "time.dt_fraction=0.2"]
    m = run_scene(None, sets, out=tmp_path / "r", progress=False, plots=False)
    assert m["stable"]
    text = (tmp_path / "r" / "stdout.txt").read_text()
    rel = [(float(b), float(g)) for b, g in re.findall(r"SIEVEPACK RELEASE \d+ BED (\S+) REGION (\S+)", text)]
    assert len(rel) == 10 and all(g == pytest.approx(b + 4.0, abs=1e-6) for b, g in rel[1:])
    assert rel[-1][0] > 0.02  # the bed grew under them


def test_above_bed_interval_defaults_to_the_landing_time():
    plan = deck_plan(load_scene(None, ["insertion.release=above_bed"]))
    landing = math.sqrt(2 * (plan["ins"]["zhi"] + 2 * plan["ins"]["r_max"]) / plan["fall_accel"])
    assert plan["interval_steps"] == math.ceil(landing / plan["dt"])
    fixed = deck_plan(load_scene(None, []))
    assert fixed["interval_steps"] == 5000 and fixed["impact"]["peak_over_r_fine"] < 0.6
    with pytest.raises(SievepackError, match="insertion.gap applies to insertion.release = 'above_bed'"):
        load_scene(None, ["insertion.gap=0.1"])

"""Rolling resistance (material.rolling_friction): the decks both engines get, the time step it bounds,
the input it refuses, and real runs of the hard cases."""
import json
import math

import numpy as np
import pytest

from conftest import SMALL_SCENE
from postproc.dumps import last_frame
from sievepack.cli import main
from sievepack.deck import render_deck
from sievepack.physics import rolling_tables, sphere_mass
from sievepack.plan import deck_plan
from sievepack.runner import run_scene
from sievepack.scene import load_scene, preset_overrides


def commands(sets):
    deck = render_deck(deck_plan(load_scene(SMALL_SCENE, sets))).replace("&\n", "")  # continued lines joined
    return [" ".join(ln.split()) for ln in deck.splitlines() if ln.strip() and not ln.lstrip().startswith("#")]


def test_lammps_puts_rolling_sds_on_every_pair_and_wall_and_takes_the_general_style():
    cmds = commands(["material.rolling_friction=0.3"])
    assert next(c for c in cmds if c.startswith("pair_style")).split()[1] == "granular"  # gran/hooke/history has no rolling
    laws = [c for c in cmds if c.startswith("pair_coeff") or "wall/gran" in c]
    assert laws and all(" rolling sds " in c and c.split("rolling sds")[1].split()[2] == "0.3" for c in laws)
    assert not any("rolling" in c for c in commands([]))  # none asked, none written


def test_liggghts_takes_epsd2_on_pairs_and_walls_with_its_coefficient():
    cmds = commands(["material.rolling_friction=0.3", "engine.name=liggghts"])
    laws = [c for c in cmds if c.startswith("pair_style") or "wall/gran" in c]
    assert laws and all("rolling_friction epsd2" in c for c in laws)
    assert any(c.startswith("fix") and "coefficientRollingFriction peratomtypepair 2 0.3 0.3 0.3 0.3" in c for c in cmds)


def test_rolling_mass_is_the_rotational_inertia_over_r_eff_squared():
    r, rho = np.array([0.01, 0.02]), 2600.0
    t = rolling_tables(r, rho, np.ones((3, 3)), 0.2, 1.0, 0.5)
    inertia = 0.4 * sphere_mass(r, rho) * r ** 2
    r_eff = r[0] * r[1] / (r[0] + r[1])
    assert t.m_roll[0, 1] == pytest.approx(inertia[0] * inertia[1] / (inertia[0] + inertia[1]) / r_eff ** 2)
    assert t.m_roll[0, 2] == pytest.approx(inertia[0] / r[0] ** 2)  # on a wall, which does not turn
    assert t.gamma_roll[0, 1] == pytest.approx(0.5 * 2 * math.sqrt(t.m_roll[0, 1]))


def test_a_stiff_rolling_spring_shortens_the_time_step():
    soft = deck_plan(load_scene(SMALL_SCENE, ["material.rolling_friction=0.3"]))
    stiff = deck_plan(load_scene(SMALL_SCENE, ["material.rolling_friction=0.3", "material.rolling_stiffness=100"]))
    plain = deck_plan(load_scene(SMALL_SCENE, []))
    assert soft["time_scales"]["rolling_s"] > soft["time_scales"]["spring_s"]  # k_roll = k_t: the contact still sets it
    assert soft["dt"] == pytest.approx(plain["dt"])
    assert stiff["time_scales"]["critical_s"] == stiff["time_scales"]["rolling_s"] and stiff["dt"] < plain["dt"] / 3


def test_the_rolling_dashpot_is_on_where_the_step_lets_it_settle_and_off_where_it_would_chatter():
    def damping(sets):
        return load_scene(SMALL_SCENE, ["material.rolling_friction=0.4"] + sets)["material"]["rolling_damping"]
    assert damping([]) == 0.5 and damping(preset_overrides("paper")) == 0.5  # 0.1 of the critical step
    assert damping(["time.dt_fraction=0.15"]) == 0.5
    assert damping(preset_overrides("fast")) == 0.0 and damping(["time.dt=1e-5"]) == 0.0  # 0.2; not known before the plan
    assert damping(["material.rolling_damping=0.2"]) == 0.2
    paper = deck_plan(load_scene(SMALL_SCENE, ["material.rolling_friction=0.4"]))["contact"]["rolling"]
    fast = deck_plan(load_scene(SMALL_SCENE, ["material.rolling_friction=0.4"] + preset_overrides("fast")))["contact"]["rolling"]
    assert paper["damping_fraction"] == 0.5 and fast["damping_fraction"] == 0.0


@pytest.mark.parametrize("sets, message", [
    (["material.rolling_friction=-0.1"], "material.rolling_friction"),
    (["material.rolling_friction=abc"], "material.rolling_friction"),
    (["material.rolling_friction=1", "material.friction_deg=0"], "frictionless sliding nothing sets a sphere rolling"),
    (["material.rolling_friction=0.2", "material.rolling_stiffness=2", "engine.name=liggghts"],
     "material.rolling_stiffness sets LAMMPS' rolling spring-dashpot"),
    # a dashpot at the fast step chattered on this scene: S_c 0.077 after 300 000 steps (none: settled in 23 000)
    (["material.rolling_friction=1", "material.rolling_damping=0.5", "time.dt_fraction=0.2"],
     "chatters above 0.15 of it and the bed never settles"),
])
def test_bad_rolling_input_is_one_line_and_exit_2(sets, message, tmp_path, capsys):
    code = main(["render", str(SMALL_SCENE), "-o", str(tmp_path / "d")] + [a for s in sets for a in ("--set", s)])
    err = capsys.readouterr().err
    assert code == 2 and message in err and len(err.strip().splitlines()) == 1 and "Traceback" not in err
    assert not (tmp_path / "d").exists()


@pytest.mark.solver
@pytest.mark.parametrize("engine, sets", [
    ("lammps", ["material.rolling_friction=1.0"]),
    ("lammps", ["material.rolling_friction=0.4", "material.rolling_stiffness=10"]),  # k_roll 10 k_t: rang undamped once
    ("liggghts", ["material.rolling_friction=1.0"]),
    ("lammps", ["material.rolling_friction=1.0", "time.dt_fraction=0.2"]),  # chattered with the old default dashpot
])
def test_rolling_hard_cases_settle_and_keep_every_sphere(engine, sets, tmp_path):
    out = tmp_path / "r"
    m = run_scene(SMALL_SCENE, [f"engine.name={engine}"] + sets, out=out, progress=False, plots=False)
    assert m["stable"] and m["n_particles"] == m["n_requested"]
    atoms = last_frame(out / "atoms.dump")
    assert np.all(np.isfinite(atoms.data))
    assert json.loads((out / "plan.json").read_text())["contact"]["rolling"]["mu_r"] == float(sets[0].split("=")[1])


@pytest.mark.solver
def test_a_wide_grading_with_rolling_resistance_settles_at_the_fast_step(tmp_path):
    # Table 2 x20 (size ratio 16) at 0.2 of the critical step, the case whose cell chattered with the old
    # default dashpot; 100 spheres settle in about 120 000 steps (5 s)
    from conftest import REPO

    out = tmp_path / "g"
    m = run_scene(REPO / "scenes" / "hard-graded.toml", ["material.rolling_friction=0.4"], out=out, progress=False,
                  analyze=False)
    assert m["stable"] and m["n_particles"] == m["n_requested"]
    assert np.all(np.isfinite(last_frame(out / "atoms.dump").data))

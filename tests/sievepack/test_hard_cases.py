"""Hard scenes that must stay numerically stable (issue 5): each a few hundred spheres, seconds each.

Every case must insert all its spheres, lose none, stay finite, keep the largest overlap under
5 % of the smaller radius of its pair, lose kinetic energy after the last batch, reach S_c and
report the time step it chose.
"""
import json

import numpy as np
import pytest

from conftest import REPO, SMALL_SCENE
from postproc.dumps import last_frame, read_contacts
from postproc.logparse import parse_log
from sievepack.errors import SievepackError
from sievepack.runner import run_scene

pytestmark = pytest.mark.solver

# Wide gradings (size ratio 16-32, both engines, five seeds each) are the graded suite below.
CASES = {
    # 164 diameters of fall (the paper's upper end) for 4 mm spheres.
    "tall-drop": (SMALL_SCENE, ["gsd.radius=0.002", "box.width=0.04", "box.depth=0.04",
                                "insertion.drop_height=0.656", "insertion.interval_steps=4000"]),
    # 1 GPa spheres: the chosen time step shrinks with the stiffness (the interval is kept at 0.15 s,
    # else 2000 steps would be 0.015 s and the batches would pile up in the insertion region).
    "stiff": (SMALL_SCENE, ["material.youngs_modulus=1e9", "insertion.interval_steps=20000"]),
    # 20 % batches landing all at once.
    "big-batches": (SMALL_SCENE, ["insertion.batch_percent=20"]),
    # r = 0.1 mm: masses of 1e-8 kg and time steps of 1e-7 s.
    "tiny-spheres": (SMALL_SCENE, ["gsd.radius=0.0001", "box.width=0.004", "box.depth=0.004",
                                   "insertion.drop_height=0.003", "insertion.interval_steps=3000"]),
    "periodic": (SMALL_SCENE, ["box.sides=periodic"]),
}


@pytest.mark.parametrize("name", sorted(CASES))
def test_hard_case_stays_stable(name, tmp_path):
    scene, overrides = CASES[name]
    out = tmp_path / name
    result = run_scene(scene, overrides, out=out, progress=False, plots=False)
    n = result["n_requested"]
    assert result["stable"], result.get("problem")
    assert result["stability_ratio"] <= result["stability_threshold"]
    assert result["n_particles"] == n  # all inserted, none lost
    atoms = last_frame(out / "atoms.dump")
    assert len(atoms) == n and np.all(np.isfinite(atoms.data))
    contacts = read_contacts(out / "contacts.dump", atoms)
    if len(contacts):
        index = {int(i): k for k, i in enumerate(atoms["id"])}
        r = atoms["radius"]
        smaller = np.minimum(r[[index[int(i)] for i in contacts["id1"]]], r[[index[int(i)] for i in contacts["id2"]]])
        assert np.max(contacts["delta"] / smaller) < 0.05
    plan = json.loads((out / "plan.json").read_text())
    # Exactly the planned spheres of every class, so the grading error is the one the counts allow.
    types = np.bincount(atoms["type"].astype(int), minlength=plan["k"] + 1)[1:]
    assert types.tolist() == plan["grading"]["class_counts"] and np.all(types >= 1)
    if "bound_at_sieves_pp" in plan["grading"]:
        assert result["grading_max_deviation_pp"] <= plan["grading"]["bound_at_sieves_pp"] + 1e-6  # radii as dumped
        assert result["gsd"]["bound_at_sieves_pp"] == plan["grading"]["bound_at_sieves_pp"]
    history = parse_log((out / "stdout.txt").read_text()).history
    all_in = plan["n_batches"] * plan["interval_steps"]
    ke_all_in = [h[3] for h in history if h[0] >= all_in][0]
    assert history[-1][3] < ke_all_in  # kinetic energy fell after the last batch
    assert 0 < result["dt"] <= 0.2 * result["dt_critical"]  # the chosen step, reported and safe
    assert result["time_scales"]["critical_s"] == result["dt_critical"]


def test_unsafe_user_time_step_is_refused_before_the_solver(tmp_path):
    with pytest.raises(SievepackError, match=r"time\.dt = 0\.001 s is above the safe bound ([0-9.e-]+) s"):
        run_scene(SMALL_SCENE, ["time.dt=1e-3"], out=tmp_path / "u", progress=False)
    assert not (tmp_path / "u").exists()  # refused before anything was written or run


@pytest.mark.xdist_group("readme-run")
def test_a_batch_waits_for_a_sphere_thrown_above_the_tallest_bed_the_domain_holds(readme_run):
    # The README's sand with 600 spheres: coarse grains landing on a bed two grains deep throw fines up
    # past the height the domain holds a bed to. Created there at that height, batch 5 overlapped one
    # (kinetic energy 0.38 -> 9.9 J) and a sphere left the domain; now each batch waits for them.
    out, proc = readme_run
    assert proc.returncode == 0, proc.stderr[-2000:]
    result = json.loads((out / "metrics.json").read_text())
    assert result["stable"] and result["n_particles"] == 600
    plan = json.loads((out / "plan.json").read_text())
    cap = plan["ins"]["zbase_cap"]
    text = (out / "stdout.txt").read_text()
    log = parse_log(text)
    assert log.waits and all(top >= cap for _, top in log.waits)  # it waited, and only while one was above
    assert result["release_waits"] == len(log.waits)
    beds = [float(line.split()[4]) for line in text.splitlines() if line.startswith("SIEVEPACK RELEASE")]
    assert len(beds) == plan["n_batches"] and max(beds) < cap  # no batch made at or over the height


HARD_GRADED = REPO / "scenes" / "hard-graded.toml"
GRADINGS = {
    # the paper's Table 2: size ratio 16, 14 classes
    "table2": ["gsd.table=../data/table2.csv"],
    # a well-graded sand of size ratio 32; a 93 mm grain on a 3 mm one needs E = 500 MPa to stay under the limit
    "wide-sand": ["gsd.table=../data/well-graded-wide.csv", "material.youngs_modulus=5e8"],
    # nothing between 0.6 and 2.36 mm: coarse grains land on a carpet of fines
    "gap-graded": ["gsd.table=../data/gap-graded.csv"],
}
SEEDS = (1, 2, 3, 4, 5)


def _graded_run(args):
    grading, engine, seed, root = args
    out = root / f"{grading}-{engine}-s{seed}"
    overrides = GRADINGS[grading] + [f"engine.name={engine}", f"insertion.seed={seed}"]
    try:
        return run_scene(HARD_GRADED, overrides, out=out, progress=False, analyze=False), out
    except SievepackError as exc:  # a lost sphere or a solver error is the failure this suite looks for
        return {"stable": False, "problem": str(exc)}, out


@pytest.mark.parametrize("engine", ["liggghts", "lammps"])
@pytest.mark.parametrize("grading", sorted(GRADINGS))
def test_wide_gradings_keep_every_sphere_over_five_seeds(grading, engine, tmp_path):
    from concurrent.futures import ThreadPoolExecutor

    # two solver processes at a time: the seeds are independent and the machine has two cores
    with ThreadPoolExecutor(2) as pool:
        results = list(pool.map(_graded_run, [(grading, engine, s, tmp_path) for s in SEEDS]))
    for seed, (result, out) in zip(SEEDS, results):
        where = f"{grading} {engine} seed {seed}"
        assert result["stable"], f"{where}: {result.get('problem')}"
        # S_c at the check that stopped the run (the final frame is one step later)
        assert result["stability_ratio_at_stop"] <= result["stability_threshold"], where
        atoms = last_frame(out / "atoms.dump")
        plan = json.loads((out / "plan.json").read_text())
        assert result["n_particles"] == plan["n"] == len(atoms), where  # all inserted, none lost
        assert np.all(np.isfinite(atoms.data)) and np.all(atoms["z"] > 0), where
        types = np.bincount(atoms["type"].astype(int), minlength=plan["k"] + 1)[1:]
        assert types.tolist() == plan["grading"]["class_counts"], where
        contacts = read_contacts(out / "contacts.dump", atoms)
        r = atoms["radius"]
        if len(contacts):  # a hundred spheres of these gradings mostly lie side by side on the floor
            index = {int(i): k for k, i in enumerate(atoms["id"])}
            smaller = np.minimum(r[[index[int(i)] for i in contacts["id1"]]], r[[index[int(i)] for i in contacts["id2"]]])
            assert np.max(contacts["delta"] / smaller) < 0.05, where
        assert np.max(np.maximum(r - atoms["z"], 0) / r) < 0.05, where  # nor pressed into the floor

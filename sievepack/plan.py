"""The deck plan: from a validated scene to every number the deck needs, in named, checked steps.

Each step is pure and returns a frozen dataclass: :func:`bed_plan` (spheres, box, the bed to
expect), :func:`contact_plan` (the linear law's tables, what S_c and the time step use),
:func:`timestep_plan`, :func:`insertion_plan` (batches, the release, the impact check) and
:func:`stop_plan`. :func:`deck_plan` runs them in order and serialises them into the plan: the
dict that is both the deck template's context and plan.json, which the runner, the studies and
postproc read. A check that fails raises SievepackError naming the scene key at fault.
Names: docs/metrics.md, "One name per quantity".
"""
from __future__ import annotations

import math
from dataclasses import dataclass
from pathlib import Path

import numpy as np

from gsd.counts import batch_counts, largest_remainder
from sievepack import __version__
from sievepack.batches import batch_clearance_time
from sievepack.consolidation import consolidation_plan
from sievepack.distribution import distribution_context
from sievepack.engines import ENGINES
from sievepack.errors import SievepackError
from sievepack.physics import (G, ContactTables, RollingTables, contact_tables, effective_modulus, head_on_impact,
                               hooke_kn, impact_speed, rolling_tables, speed_for_overlap, sphere_mass, time_scales)
from sievepack.primes import prime_seeds
from sievepack.scene import REPO, ROLLING_DASHPOT_DT_FRACTION, SAFE_DT_FRACTION, SCHEMA, Scene
from sievepack.sizes import SizeClasses, size_classes

MIN_BOX_DIAMETERS = 4  # a walled box narrower than this many largest diameters is refused (wall layers)
# A periodic cell has no walls; under 2 largest diameters a coarse grain and its own image would
# squeeze one sphere between them, so the cell would be a crystal of one grain, not a soil.
MIN_PERIODIC_DIAMETERS = 2
POROSITY_GUESS = 0.42
# The domain's top is one largest diameter above the insertion region, closed by a lid (a wall): a
# sphere thrown up from the bed bounces back into play, the neighbour bins cover the work instead of
# empty space, and a sphere fast enough to pass through the lid leaves the domain (a run blowing up
# fails at once). A shrink-wrapped top (boundary "fm") was tried first: it kept thrown spheres too,
# but a blowing-up run then grew its box without end instead of failing.
HEADROOM_DIAMETERS = 1.0
# Neighbour skin, in smallest radii. From the sweep in docs/bench.md (base protocol, N 1000, 1 rank):
# 0.25, 0.5, 1 and 2 r_min took 80, 73, 71 and 67 s, with no dangerous build at any. Falling spheres
# set the rebuilds (one per 14 steps at 1 r_min), so a wider skin saves them; but it makes the
# settling steps dearer (0.45, 0.47, 0.53, 0.54 ms), where a dense bed spends its time. 1 r_min was
# kept: 2 r_min's 6 % is one run on a shared machine, and the old 0.5 r_min rebuilt twice as often.
SKIN_RADII = 1.0
# Neighbour lists by size (LAMMPS' `neighbor multi` with `comm_modify mode multi`, Shire, Hanley and
# Stratford's method) once the largest radius is more than this many smallest ones, with one
# collection of radii per such factor: a single bin grid is sized by the coarsest pair's cutoff, so
# on a graded bed each bin holds many fines, each checked against every sphere of 27 such bins. On
# the demo's Table 2 x20 cell (3 batches, 2 ranks, docs/bench.md): bin 83.7 s; multi with one
# collection per class (14) 57.4 s; collections of radius ratio 4 (2), 2.5 (3) and 2 (4): 51.7, 49.6
# and 52.3 s. On mono spheres the two are one method.
COLLECTION_RADIUS_RATIO = 2.5


def display_path(path) -> str:
    """A path as the deck's comments show it: relative to the repository when inside it."""
    p = Path(path)
    try:
        return str(p.resolve().relative_to(REPO))
    except (ValueError, OSError):
        return str(path)


@dataclass(frozen=True)
class Bed:
    """The spheres and the box: how many, their extreme sizes, the bed height to expect (m)."""
    n: int
    width: float
    depth: float
    periodic: bool
    r_min: float
    r_max: float
    height_estimate: float  # at porosity POROSITY_GUESS

    @property
    def d_max(self) -> float:
        return 2 * self.r_max


def bed_plan(scene: Scene, sizes: SizeClasses) -> Bed:
    src, box, part = scene.source, scene["box"], scene["particles"]
    r = sizes.radii
    periodic = box["sides"] == "periodic"
    d_max = 2 * r.max()
    least = MIN_PERIODIC_DIAMETERS if periodic else MIN_BOX_DIAMETERS
    for key in ("width", "depth"):
        if box[key] < least * d_max:
            raise SievepackError(f"{src}: box.{key} = {box[key]:g} m is narrower than {least} largest diameters "
                                 f"({least * d_max:g} m{' for a periodic cell' if least != MIN_BOX_DIAMETERS else ''}); "
                                 "widen the box or shrink the spheres")
    area = box["width"] * box["depth"]
    if part["target_height"] is not None:
        n = int(math.ceil(part["target_height"] * area * (1 - POROSITY_GUESS) / sizes.mean_volume))
    else:
        n = part["count"]
    return Bed(n=n, width=box["width"], depth=box["depth"], periodic=periodic, r_min=float(r.min()),
               r_max=float(r.max()), height_estimate=n * sizes.mean_volume / (area * (1 - POROSITY_GUESS)))


@dataclass(frozen=True)
class Contact:
    """The contact law: per-type-pair tables, the normal stiffness S_c and the time step use, the
    impact speed the Hooke law is evaluated at (m/s) and the damping the integrator applies."""
    model: str
    youngs: float            # effective E (material.youngs_modulus x stiffness_scale), Pa
    tables: ContactTables
    kn: np.ndarray           # normal stiffness per type pair, N/m (LIGGGHTS' own for contact.model = hooke)
    v_char: float
    y_wall: float | None     # effective sphere-wall modulus of the Hooke law, Pa (None for hooke/stiffness)
    local_damping: float     # YADE's alpha, 0 when the contacts carry dashpots instead
    rotate: bool
    # friction coefficients while the spheres are deposited (material.deposition_friction_deg between
    # spheres, the walls' own), restored to tables.mu before the final settling; None: tables.mu throughout
    mu_deposit: np.ndarray | None = None
    rolling: RollingTables | None = None  # material.rolling_friction > 0


# LIGGGHTS' rolling_friction epsd2 sets its rolling stiffness itself: k_r = 2.25 mu_r^2 R_eff^2 kn (a torque
# per radian, Iwashita and Oda's form as LIGGGHTS has it), which is k_roll = 2.25 mu_r^2 kn per unit of
# rolling displacement R_eff theta; it has no rolling dashpot.
EPSD2_STIFFNESS = 2.25


def contact_plan(scene: Scene, sizes: SizeClasses) -> Contact:
    mat, ins = scene["material"], scene["insertion"]
    r = sizes.radii
    youngs = mat["youngs_modulus"] * mat["stiffness_scale"]
    model = scene["contact"]["model"]
    # Local damping dissipates through the integrator, so its contacts get no dashpots (as in YADE).
    contact_damping = mat["damping"] if mat["damping_model"] == "restitution" else 0.0
    tables = contact_tables(r, mat["density"], youngs, mat["poisson"], mat["wall_poisson"],
                            mat["friction_deg"], mat["wall_friction_deg"], contact_damping)
    v_imp = impact_speed(ins["drop_height"])
    y_pw = None
    if model == "hooke":
        # LIGGGHTS' own stiffness at the impact speed, for S_c and the spring time.
        m = sphere_mass(r, mat["density"])
        y_pp = effective_modulus(youngs, mat["poisson"], youngs, mat["poisson"])
        y_pw = effective_modulus(youngs, mat["poisson"], youngs, mat["wall_poisson"])
        kn = np.zeros_like(tables.kn)
        k = len(r)
        kn[:k, :k] = hooke_kn(np.outer(r, r) / np.add.outer(r, r), np.outer(m, m) / np.add.outer(m, m), y_pp, v_imp)
        kn[:k, k] = kn[k, :k] = hooke_kn(r, m, y_pw, v_imp)
        kn[k, k] = kn[:k, k].max()
    else:
        kn = tables.kn
    mu_deposit, dep = None, mat["deposition_friction_deg"]
    if dep is not None and dep != mat["friction_deg"]:
        k = len(r)
        mu_deposit = tables.mu.copy()
        mu_deposit[:k, :k] = math.tan(math.radians(dep))
    rolling = None
    mu_r = mat["rolling_friction"]
    if mu_r > 0:
        if scene["engine"]["name"] == "liggghts":
            rolling = rolling_tables(r, mat["density"], EPSD2_STIFFNESS * mu_r ** 2 * kn, mu_r, 1.0, 0.0)
        else:
            rolling = rolling_tables(r, mat["density"], tables.kt, mu_r, mat["rolling_stiffness"], mat["rolling_damping"])
    return Contact(model=model, youngs=youngs, tables=tables, kn=kn, v_char=v_imp, y_wall=y_pw,
                   local_damping=mat["damping"] if mat["damping_model"] == "local" else 0.0,
                   rotate=mat["friction_deg"] > 0 or mat["wall_friction_deg"] > 0 or bool(dep) or mu_r > 0,
                   mu_deposit=mu_deposit, rolling=rolling)


@dataclass(frozen=True)
class TimeStep:
    dt: float          # s
    scales: dict       # the critical step and the time scales it is the shortest of, s
    safe: float        # SAFE_DT_FRACTION x the critical step, s


def timestep_plan(scene: Scene, sizes: SizeClasses, contact: Contact) -> TimeStep:
    src, mat, time_ = scene.source, scene["material"], scene["time"]
    scales = time_scales(sizes.radii, mat["density"], contact.youngs, mat["poisson"], contact.kn, contact.v_char,
                         contact.rolling)
    safe = SAFE_DT_FRACTION * scales["critical_s"]
    if time_["dt"] is not None:
        dt = time_["dt"]
        if dt > safe and not time_["force"]:
            raise SievepackError(
                f"{src}: time.dt = {dt:g} s is above the safe bound {safe:.4g} s "
                f"({SAFE_DT_FRACTION} x the critical step {scales['critical_s']:.4g} s, the shortest of Rayleigh "
                f"{scales['rayleigh_s']:.4g} s, Hertz {scales['hertz_s']:.4g} s and contact {scales['spring_s']:.4g} s); "
                f"use time.dt <= {safe:.4g} or set time.force = true")
    else:
        dt = time_["dt_fraction"] * scales["critical_s"]
        if time_["dt_fraction"] > SAFE_DT_FRACTION and not time_["force"]:
            raise SievepackError(
                f"{src}: time.dt_fraction = {time_['dt_fraction']:g} gives dt = {dt:.4g} s, above the safe bound "
                f"{safe:.4g} s ({SAFE_DT_FRACTION} x the critical step); lower it or set time.force = true")
    damped = contact.rolling is not None and float(np.max(contact.rolling.gamma_roll)) > 0
    if damped and dt > ROLLING_DASHPOT_DT_FRACTION * scales["critical_s"] and not time_["force"]:
        # Measured on a 531-sphere mono cell at mu_r 1 (docs/physics.md, Rolling resistance): at 0.2 of the
        # critical step a dashpot of 0.5 of critical left S_c at 0.17-0.55 after 1.6-2.1e6 steps (kinetic
        # energy 1e-11 J: a chatter bounded by the rolling slider), one of 0.2 did not settle in 6.2e5; at
        # 0.15 the 0.5 dashpot settled, and without one the cell settles at 0.2 in half the steps it needs at 0.1.
        raise SievepackError(
            f"{src}: material.rolling_damping = {mat['rolling_damping']:g} with a time step of "
            f"{dt / scales['critical_s']:.3g} of the critical one: LAMMPS' rolling dashpot, integrated explicitly, "
            f"chatters above {ROLLING_DASHPOT_DT_FRACTION:g} of it and the bed never settles; lower time.dt_fraction "
            f"to {ROLLING_DASHPOT_DT_FRACTION:g} or set material.rolling_damping = 0 (the default at larger steps)")
    return TimeStep(dt=dt, scales=scales, safe=safe)


@dataclass(frozen=True)
class Insertion:
    """Batches and where they start: sizes, spacing in steps, the region (m), the release geometry
    (_release_geometry), the fall's acceleration (m/s^2), the wait for the last batch, the impact."""
    batch: int
    n_batches: int
    interval_steps: int
    fall_steps: int
    region: tuple            # xlo, xhi, ylo, yhi, zlo, zhi
    release: dict
    fall_accel: float
    clearance_s: float
    seed: int                # the batch drawing's seed (a prime derived from insertion.seed)
    impact: dict


def insertion_plan(scene: Scene, sizes: SizeClasses, bed: Bed, contact: Contact, step: TimeStep) -> Insertion:
    src, ins = scene.source, scene["insertion"]
    dt = step.dt
    interval = ins["interval_steps"] if ins["interval_s"] is None else max(1, int(round(ins["interval_s"] / dt)))
    batch = max(1, int(round(bed.n * ins["batch_percent"] / 100.0)))
    n_batches = int(math.ceil(bed.n / batch))
    margin = 1.001 * bed.r_max
    xlo, xhi = (0.0, bed.width) if bed.periodic else (margin, bed.width - margin)
    ylo, yhi = (0.0, bed.depth) if bed.periodic else (margin, bed.depth - margin)
    packed = batch * sizes.mean_volume / (ins["volume_fraction"] * (xhi - xlo) * (yhi - ylo))
    thickness = region_thickness(ins["release"], packed, bed.d_max)
    if ins["volume_fraction"] > 0.3:
        raise SievepackError(f"{src}: insertion.volume_fraction = {ins['volume_fraction']:g} is too dense for "
                             f"overlap-free random insertion; use at most 0.3")
    release = _release_geometry(scene, bed.n, bed.height_estimate, thickness, bed.d_max, batch)
    release["above_bed_thickness"] = region_thickness("above_bed", packed, bed.d_max)
    # Local damping scales gravity on a falling sphere by (1 - alpha), so batches clear the region later.
    fall_accel = G * (1.0 - contact.local_damping)
    impact = impact_check(scene, sizes.radii, contact.kn, release, fall_accel, contact.youngs)
    if ins["release"] == "above_bed" and ins["interval_s"] is None and \
            ins["interval_steps"] == SCHEMA["insertion"]["interval_steps"][0]:
        # Not given: each batch comes when the last has landed (its fall from the region's top, one
        # largest diameter into the bed). The paper's 5000 steps belong to its 4 m fall.
        interval = int(math.ceil(math.sqrt(2.0 * release["fall_to_land"] / fall_accel) / dt))
    # Released on the bed faster than a batch lands (a stream, as the paper's 5000 steps from 4 m), the
    # spheres still falling are not the bed: its top is then that of the spheres slower than half the
    # speed the newest batch has gained by the next release.
    stream = ins["release"] == "above_bed" and interval * dt < math.sqrt(2.0 * release["fall_to_land"] / fall_accel)
    release["bed_speed"] = 0.5 * fall_accel * interval * dt if stream else None
    if release["zbase_cap"] is not None:
        # A sphere above the tallest bed the domain holds stays above it for at most the flight from there
        # to the lid and back; a batch waits twice that, in MAX_WAITS waits, for it to come down.
        flight = 2.0 * math.sqrt(2.0 * max(release["height"] - release["zbase_cap"], bed.d_max) / fall_accel)
        release["max_waits"] = MAX_WAITS
        release["wait_steps"] = int(math.ceil(2.0 * flight / MAX_WAITS / dt))
    # Free fall from the top of the insertion region to the floor (or the bed), as the wait after the last batch.
    fall_steps = int(math.ceil(math.sqrt(2.0 * release["fall_to_land"] / G) / dt))
    return Insertion(batch=batch, n_batches=n_batches, interval_steps=interval, fall_steps=fall_steps,
                     region=(xlo, xhi, ylo, yhi, release["zlo"], release["zhi"]), release=release,
                     fall_accel=fall_accel, clearance_s=batch_clearance_time(thickness, bed.d_max, fall_accel),
                     seed=prime_seeds(ins["seed"], 2)[0], impact=impact)


@dataclass(frozen=True)
class Stop:
    """When the deck stops: S_c at or below the threshold with enough contacts, checked every
    check_every steps, at most max_checks times after the insertion."""
    stability_threshold: float
    definition: str
    check_every: int
    max_checks: int
    min_contacts: float
    all_in_contact: bool
    max_steps: int


def stop_plan(scene: Scene, bed: Bed, ins: Insertion) -> Stop:
    src, stop = scene.source, scene["stop"]
    insertion_steps = ins.n_batches * ins.interval_steps + ins.fall_steps
    if insertion_steps >= stop["max_steps"]:
        raise SievepackError(f"{src}: stop.max_steps = {stop['max_steps']} is used up by the {ins.n_batches} batches "
                             f"x {ins.interval_steps} steps of insertion and the {ins.fall_steps} steps the last batch "
                             f"takes to land; raise it")
    return Stop(stability_threshold=stop["stability_ratio"], definition=stop["definition"], check_every=stop["check_every"],
                max_checks=int(math.ceil((stop["max_steps"] - insertion_steps) / stop["check_every"])),
                min_contacts=stop["min_contacts_per_sphere"] * bed.n, all_in_contact=stop["all_in_contact"],
                max_steps=stop["max_steps"])


def deck_plan(scene: Scene) -> dict:
    """Every step in order, serialised: the deck template's context and plan.json."""
    sizes = size_classes(scene)
    bed = bed_plan(scene, sizes)
    contact = contact_plan(scene, sizes)
    step = timestep_plan(scene, sizes, contact)
    ins = insertion_plan(scene, sizes, bed, contact, step)
    stop = stop_plan(scene, bed, ins)
    engine = ENGINES[scene["engine"]["name"]]
    return serialise(scene, sizes, bed, contact, step, ins, stop, engine)


def _wall_terms(periodic: bool, width: float, depth: float) -> tuple[str, str]:
    """Per-sphere overlap with the walls and the number of walls touched, as atom-variable formulas."""
    over = ["(c_rad-z)*(z<c_rad)"]
    count = ["(z<c_rad)"]
    if not periodic:
        for axis, size in (("x", width), ("y", depth)):
            over += [f"(c_rad-{axis})*({axis}<c_rad)", f"({axis}+c_rad-{size:.10g})*({axis}>{size:.10g}-c_rad)"]
            count += [f"({axis}<c_rad)", f"({axis}>{size:.10g}-c_rad)"]
    return "+".join(over), "+".join(count)


def neighbor_collections(engine, bed: Bed) -> list[float]:
    """Upper bounds of the radius collections for `neighbor multi` (empty: one bin grid, `neighbor bin`).

    Geometric in radius, about COLLECTION_RADIUS_RATIO apart, the last the largest radius; only where
    the engine has size-aware lists and the grading spans more than one such factor."""
    ratio = bed.r_max / bed.r_min
    n = math.ceil(math.log(ratio) / math.log(COLLECTION_RADIUS_RATIO) - 1e-9) if ratio > 1 else 1
    if not engine.multi_neighbor or n < 2:
        return []
    return [bed.r_min * ratio ** (i / n) for i in range(1, n + 1)]


def serialise(scene: Scene, sizes: SizeClasses, bed: Bed, contact: Contact, step: TimeStep, ins: Insertion,
              stop: Stop, engine) -> dict:
    """The plan as one JSON-able dict, numbers unformatted (the templates' filters format them)."""
    mat, out = scene["material"], scene["output"]
    k, r, t = sizes.k, sizes.radii, contact.tables
    xlo, xhi, ylo, yhi, zlo, zhi = ins.region
    wall_overlap, wall_count = _wall_terms(bed.periodic, bed.width, bed.depth)
    if contact.model == "hooke":
        wall_force = (f"16/15*sqrt(c_rad)*{contact.y_wall:.10g}*(15*{mat['density']:.10g}*4/3*PI*c_rad^3*"
                      f"{contact.v_char:.10g}^2/(16*sqrt(c_rad)*{contact.y_wall:.10g}))^0.2*v_wdel")
    else:
        wall_force = f"{contact.youngs:.10g}*c_rad*v_wdel"
    return {
        "version": __version__, "name": scene.name, "source": display_path(scene.source), "engine": engine.name,
        "periodic": bed.periodic,
        "engine_context": engine.deck_context(scene, t, contact.mu_deposit, contact.rolling),
        "sc_pair_force": engine.sc_pair_force,
        "box": {"width": bed.width, "depth": bed.depth, "height": ins.release["height"]},
        "k": k, "ntypes": k + 1, "n": bed.n, "batch": ins.batch, "n_batches": ins.n_batches,
        "interval_steps": ins.interval_steps, "fall_steps": ins.fall_steps,
        "skin": max(SKIN_RADII * bed.r_min, 1e-6), "neighbor_collections": neighbor_collections(engine, bed), "dt": step.dt, "time_scales": step.scales, "safe_dt": step.safe,
        "dt_check_fraction": SAFE_DT_FRACTION, "rotate": contact.rotate, "bed_height_estimate": bed.height_estimate,
        "contact": {
            "model": contact.model, "restitution": t.restitution, "kn": t.kn.tolist(), "kt": t.kt.tolist(),
            "gamman": t.gamman.tolist(), "gammat": t.gammat.tolist(),
            "mu": (t.mu if contact.mu_deposit is None else contact.mu_deposit).tolist(),
            "mu_restore": None if contact.mu_deposit is None else t.mu.tolist(),
            "deposition_friction_deg": None if contact.mu_deposit is None else mat["deposition_friction_deg"],
            "friction_deg": mat["friction_deg"],
            "youngs": [contact.youngs] * (k + 1), "poisson": [mat["poisson"]] * k + [mat["wall_poisson"]],
            "restitution_table": np.full((k + 1, k + 1), t.restitution).tolist(), "v_char": contact.v_char,
            "kn_matrix": contact.kn.tolist(),
            "rolling": None if contact.rolling is None else {
                "mu_r": mat["rolling_friction"], "k_roll": contact.rolling.k_roll.tolist(),
                "gamma_roll": contact.rolling.gamma_roll.tolist(), "mu_roll": contact.rolling.mu_roll.tolist(),
                # of critical; LIGGGHTS' epsd2 has no dashpot
                "damping_fraction": 0.0 if scene["engine"]["name"] == "liggghts" else mat["rolling_damping"]},
        },
        "ins": {"xlo": xlo, "xhi": xhi, "ylo": ylo, "yhi": yhi, "zlo": zlo, "zhi": zhi, "seed": ins.seed,
                "release": scene["insertion"]["release"], "gap": ins.release["gap"], "r_max": bed.r_max,
                "zbase_cap": ins.release["zbase_cap"], "bed_speed": ins.release.get("bed_speed"),
                "wait_steps": ins.release.get("wait_steps"), "max_waits": ins.release.get("max_waits")},
        "impact": ins.impact,
        "density": mat["density"], "e_min": mat["e_min"], "e_max": mat["e_max"],
        "dist": _dist_context(sizes, scene["insertion"]["seed"]),
        "sc_definition": stop.definition, "wall_overlap": wall_overlap, "wall_count": wall_count,
        "wall_force": wall_force, "stability_threshold": stop.stability_threshold, "check_every": stop.check_every,
        "max_checks": stop.max_checks, "min_contacts": stop.min_contacts, "all_in_contact": stop.all_in_contact,
        "max_steps": stop.max_steps, "thermo_every": out["thermo_every"],
        "vtk": out["vtk"], "peak_overlap": out["peak_overlap"], "youngs_effective": contact.youngs,
        "soft_particles": contact.youngs < 5e6, "local_damping": contact.local_damping,
        "poisson": mat["poisson"], "wall_poisson": mat["wall_poisson"],
        "batch_include": "batches/batch_${batch}.lmp", "clearance_s": ins.clearance_s, "fall_accel": ins.fall_accel,
        "grading": _grading_plan(sizes, bed.n, ins.batch, ins.n_batches, g_tol=scene["gsd"]["tolerance"]),
        "consolidation": consolidation_plan(scene, r, sizes.number_fractions, contact.youngs, bed.periodic, bed.n),
        "start": None,  # a deck that starts from a finished run's specimen names its restart file here
        # seconds of wall time between checkpoints (None: none); "resume": where a resumed deck goes on from
        "checkpoint_s": out["checkpoint_minutes"] * 60.0 if out["checkpoint_minutes"] > 0 and engine.checkpoints else None,
        "resume": None,
        "sizes": {"radii": r.tolist(), "number_fractions": sizes.number_fractions.tolist(),
                  "mass_fractions": sizes.mass_fractions.tolist(), "source": sizes.source,
                  "fidelity": sizes.fidelity,
                  # the target as loaded (units, normalisation and inline rows applied), at the table's own scale
                  "target": None if sizes.table is None else {
                      "size_m": sizes.table.sizes_m.tolist(), "passing_mass": sizes.table.passing_mass.tolist()}},
    }

ABOVE_BED_MIN_THICKNESS = 1.1  # largest diameters: the thinnest batch region of the above-bed release
MAX_WAITS = 16  # the waits of an above-bed batch for a sphere thrown above the tallest bed the domain holds
BED_ALLOWANCE = 1.25  # the tallest bed an above-bed release leaves room for, over the estimate at POROSITY_GUESS


def region_thickness(release: str, packed: float, d_max: float) -> float:
    """Height of a batch's region (m): ``packed`` (the batch at insertion.volume_fraction), but at least
    2.5 largest diameters (room for random placement), or 1.1 under the above-bed release, whose
    fall from the region's top is the impact the check limits."""
    return max((2.5 if release == "fixed" else ABOVE_BED_MIN_THICKNESS) * d_max, packed)


def _release_geometry(scene: Scene, n: int, bed_height: float, thickness: float, d_max: float, batch: int) -> dict:
    """Where batches start, the domain height, and how far a sphere falls (m).

    fixed: the region is [drop_height, drop_height + thickness] above the floor.
    above_bed: the region is [gap, gap + thickness] above the bed's top at each batch (the deck
    shifts every batch by the highest sphere top at that moment), so the domain only needs the
    final bed, one region and room for a sphere thrown up from it.
    ``fall``: the longest free fall of a sphere centre before it meets the bed, for the impact check;
    ``fall_to_land``: the fall the last batch is given to land.
    """
    src, ins, box = scene.source, scene["insertion"], scene["box"]
    r_max = d_max / 2
    if ins["release"] == "fixed":
        zlo = ins["drop_height"]
        zhi = zlo + thickness
        if bed_height + d_max > zlo:
            raise SievepackError(
                f"{src}: insertion.drop_height = {zlo:g} m is below the top of the expected bed "
                f"(about {bed_height:.3g} m for {n} spheres at porosity {POROSITY_GUESS}); raise the drop height, "
                f"widen the box, insert fewer spheres or use insertion.release = 'above_bed'")
        height = box["height"] if box["height"] is not None else zhi + HEADROOM_DIAMETERS * d_max
        top, gap, min_drop = zhi, None, bed_height + d_max
        zbase_cap = None
        fall = zhi - r_max
        fall_to_land = zhi
    else:
        gap = ins["gap"] if ins["gap"] is not None else d_max
        zlo, zhi = gap, gap + thickness
        bed_top = BED_ALLOWANCE * bed_height + d_max
        height = box["height"] if box["height"] is not None else bed_top + zhi + HEADROOM_DIAMETERS * d_max
        top, min_drop = bed_top + zhi, None
        # the tallest bed the domain holds under its region and headroom (bed_top when box.height is not set)
        zbase_cap = height - zhi - HEADROOM_DIAMETERS * d_max
        # a coarse centre starts at most r_max below the region's top and stops r_max above the fine
        # sphere it lands on; with that fine sphere in a dip up to d_max below the bed's top, it falls zhi
        fall = zhi
        fall_to_land = zhi + d_max
    if top > height:
        raise SievepackError(
            f"{src}: the insertion region reaches z = {top:.4g} m, above box.height = {height:g} m "
            f"(a batch of {batch} spheres needs {thickness:.3g} m at solid fraction {ins['volume_fraction']}"
            f"{'' if gap is None else f', {gap:g} m above a bed of up to {top - zhi:.3g} m'}); "
            f"raise box.height or lower insertion.{'drop_height' if gap is None else 'gap'}")
    return {"zlo": zlo, "zhi": zhi, "height": height, "gap": gap, "thickness": thickness,
            "fall": fall, "fall_to_land": fall_to_land, "min_drop": min_drop, "zbase_cap": zbase_cap}


def impact_check(scene: Scene, radii, kn: np.ndarray, release: dict, accel: float, youngs: float) -> dict:
    """The head-on impact estimate (physics.head_on_impact) of the scene; refuses one above insertion.impact_limit.

    The arrival speed is that of a free fall over ``release["fall"]`` at ``accel`` (g, or
    g (1 - alpha) under local damping). The refusal names every key that fixes the scene and
    the value it needs; each acts through the speed (drop height, gap) or through sqrt(rho/E).
    """
    mat, ins, src = scene["material"], scene["insertion"], scene.source
    speed = math.sqrt(2.0 * accel * max(release["fall"], 0.0))
    est = head_on_impact(radii, mat["density"], kn, speed)
    limit = ins["impact_limit"]
    out = {"speed_m_s": speed, "fall_m": release["fall"], "r_coarse": est.r_coarse, "r_fine": est.r_fine,
           "support": est.support, "fine_on_support": est.fine_on_support, "coarse_on_fine": est.coarse_on_fine,
           "direct_on_floor": est.direct,
           "peak_over_r_fine": est.peak, "limit": limit}
    if est.peak <= limit:
        return out
    v_ok = speed_for_overlap(est, limit)
    fall_ok = v_ok ** 2 / (2.0 * accel)
    thickness = release["thickness"]
    fixes = [f"material.youngs_modulus >= {mat['youngs_modulus'] * (est.peak / limit) ** 2:.3g} Pa "
             f"(overlap goes as 1/sqrt(E); the time step shrinks by the same factor)"]
    r_max = est.r_coarse
    if ins["release"] == "fixed":
        drop_ok = fall_ok + r_max - thickness
        if drop_ok >= release["min_drop"]:
            fixes.append(f"insertion.drop_height <= {drop_ok:.3g} m")
        else:
            fixes.append(f"insertion.drop_height: no fixed height does (it would need <= {drop_ok:.3g} m, "
                         f"below the final bed's top at about {release['min_drop']:.3g} m)")
    thickness = release["above_bed_thickness"]
    gap_ok = fall_ok - thickness
    if gap_ok > 0:
        fixes.append(f"insertion.release = 'above_bed' with insertion.gap <= {gap_ok:.3g} m"
                     if ins["release"] == "fixed" else f"insertion.gap <= {gap_ok:.3g} m")
    else:
        thinnest = ABOVE_BED_MIN_THICKNESS * 2 * r_max
        fixes.append(f"insertion.release = 'above_bed': not on its own, a batch region is at least "
                     f"{thinnest:.3g} m tall" + (f" (and this one is {thickness:.3g} m: lower insertion.batch_percent "
                                                  f"or raise insertion.volume_fraction)" if thickness > thinnest else ""))
    fixes.append("gsd.scale: no value does (under the linear law the overlap over the radius at a given "
                 "speed is the same at every scale)")
    raise SievepackError(
        f"{src}: a sphere of radius {est.r_coarse:.3g} m arriving at {speed:.3g} m/s (a {release['fall']:.3g} m fall) "
        f"squarely on one of radius {est.r_fine:.3g} m resting on the {est.support} would overlap it by "
        f"{est.peak:.2f} of its radius, above insertion.impact_limit = {limit:g}: fine spheres would be pushed "
        f"through the floor or their neighbours. Any one of these fixes it: " + "; ".join(fixes))


THROUGHPUT_GUESS = 1.0e7  # particle-steps per second of one run, for estimates before any run says better


def plan_cost(plan: dict, n: int | None = None) -> float:
    """Particle-steps of a deck plan up to twenty settling checks (most runs stop within them), for ``n`` spheres."""
    n = plan["n"] if n is None else n
    return n * (plan["n_batches"] * plan["interval_steps"] + plan["fall_steps"] + 20 * plan["check_every"])


def grading_warning(plan: dict) -> str | None:
    """One sentence when the plan's N cannot meet gsd.tolerance at the sieves: the N it needs and its cost."""
    g = plan["grading"]
    if g.get("meets_tolerance", True):
        return None
    need = g.get("n_for_tolerance")
    if need is None:
        return (f"the {plan['k']} size classes alone are {g['discretisation_at_sieves_pp']:.3g} pp off the table "
                f"at a sieve, above gsd.tolerance = {g['tolerance_pp']:g} pp, whatever N; raise gsd.classes")
    cost = plan_cost(plan, need) / THROUGHPUT_GUESS
    return (f"with {plan['n']} spheres the mass passing at the sieves can be off by up to "
            f"{g['bound_at_sieves_pp']:.3g} pp, above gsd.tolerance = {g['tolerance_pp']:g} pp; "
            f"{need} spheres would meet it (about {cost / 60:.0f} min of solver time at "
            f"{THROUGHPUT_GUESS:.0e} particle-steps/s)")


def _grading_plan(sizes: SizeClasses, n: int, batch: int, n_batches: int, g_tol: float) -> dict:
    """Whole-sphere counts per class and per batch, and the grading error at the sieves they allow.

    Classes from a sieve table get the counts of Discretisation.counts (mass passing closest to
    the table's); a mix keeps its number fractions (largest remainder). Every batch carries its
    share of every class (gsd.counts.batch_counts).
    """
    if sizes.table is not None:
        counts = sizes.discretisation.counts(n)
    else:
        counts = largest_remainder(sizes.number_fractions * n, n)
    sizes_per_batch = [batch] * (n_batches - 1) + [n - batch * (n_batches - 1)]
    per = batch_counts(counts, sizes_per_batch)
    if per[0, 0] == 0:
        # LIGGGHTS refuses a granular system whose atom types do not start from 1 ("Atom types must
        # start from 1"), so the first batch trades one sphere for one of the finest class.
        later = int(np.flatnonzero(per[:, 0])[0])
        common = int(np.argmax(per[0]))
        per[0, 0] += 1
        per[0, common] -= 1
        per[later, 0] -= 1
        per[later, common] += 1
    out = {"class_counts": counts.tolist(), "batch_class_counts": per.tolist()}
    if sizes.table is not None:
        retained = 100.0 - sizes.table.fines_percent
        count_pp = sizes.discretisation.count_error_pp(counts, retained)
        disc_pp = float(sizes.discretisation.deviation_at_sieves_pp.max())
        out.update({"count_bound_pp": count_pp, "discretisation_at_sieves_pp": disc_pp,
                    "bound_at_sieves_pp": count_pp + disc_pp, "tolerance_pp": g_tol})
        out["meets_tolerance"] = count_pp + disc_pp <= g_tol
        if not out["meets_tolerance"]:
            out["n_for_tolerance"] = sizes.discretisation.n_for(g_tol, retained)
    return out


def _dist_context(sizes: SizeClasses, seed: int) -> dict:
    fid = sizes.fidelity
    return distribution_context(sizes.radii, sizes.number_fractions, display_path(sizes.source), seed + 1,
                                fid.get("rule", "exact"), fid.get("max_deviation_at_sieves_pp", 0.0),
                                fid.get("sup_deviation_pp", 0.0))

"""The consolidation plan: from a scene's [consolidation] section to the numbers its deck stages need.

Pure: the levels, the loading rate each runs at, the servo's constants and the checks made before a
run (the overlap the highest stress presses into the contacts, a rate that is not quasi-static).
The deck stages are templates/lammps/consolidate.lmp.j2; what is measured of them, postproc.stress.

The servo (docs/consolidation.md, The servo): every step the lid moves by GAIN x (target - measured)
x area / (the summed stiffness of its contacts), as PFC's and YADE's stress-controlled walls do, so
the contacts under it alone would take up the error within a few steps; a periodic box's side
deforms affinely by GAIN x (target - measured) / M_affine, M_affine the modulus of the linear law's
contacts under an affine strain. Both are capped at the level's strain rate.
"""
from __future__ import annotations

import math

import numpy as np

from sievepack.errors import SievepackError

GAIN = 0.5
# Under gravity a level also waits until at most this many spheres touch nothing (a deposited bed has a few
# caged fines at most: the demo's 0.3 % of 7700 rest on something, 23 touch nothing)
MAX_FALLING_FRACTION = 0.005
# Mean-field packing for the overlap estimate: porosity and coordination of a settled bed of the
# linear law (Table 2 x20: 0.32-0.36, 4.5; the base scene 0.36, 5.0).
EST_POROSITY = 0.36
EST_COORDINATION = 4.5
OVERLAP_WARN = 0.01
OVERLAP_REFUSE = 0.05
QUASI_STATIC_I = 1e-3
# Under an affine strain the linear law's contacts give M = Z N kn <l^2> <n^4> / V; with kn = E r_eff,
# l = d, <n^4> = 1/5 and N/V from the porosity, M is about this many E, whatever the size.
AFFINE_MODULUS_E = 0.25


def mean_overlap_over_radius(stress: float, youngs: float) -> float:
    """The mean contact's overlap over its radius under ``stress`` (Pa), linear law kn = E r_eff.

    Love-Weber: sigma = N_c <f l> / (3 V) with N_c = Z N / 2 and N / V = (1 - n) / (pi d^3 / 6), so
    <f> = pi d^2 sigma / ((1 - n) Z); over kn r = E r^2 that is 4 pi sigma / ((1 - n) Z E)."""
    return 4.0 * math.pi * stress / ((1.0 - EST_POROSITY) * EST_COORDINATION * youngs)


def inertial_number(strain_rate: float, d_mean: float, density: float, stress: float) -> float:
    """I = strain rate x d_mean x sqrt(density / stress) (GDR MiDi): under 1e-3 a granular flow is quasi-static."""
    return strain_rate * d_mean * math.sqrt(density / stress)


def strain_rate_for(inertial: float, d_mean: float, density: float, stress: float) -> float:
    return inertial / (d_mean * math.sqrt(density / stress))


def consolidation_plan(scene, radii, number_fractions, youngs: float, periodic: bool, n: int) -> dict | None:
    """The [consolidation] part of the deck plan (None when consolidation.mode is off); raises on what cannot run."""
    c, src = scene["consolidation"], scene.source
    if c["mode"] == "off":
        return None
    if c["mode"] == "isotropic" and not periodic:
        raise SievepackError(f"{src}: consolidation.mode = 'isotropic' needs box.sides = 'periodic' (the periodic box's "
                             f"sides are servo-controlled; a walled box's moving side walls are not built yet): use a "
                             f"periodic cell, or mode = 'oedometric' for the walled box")
    density = scene["material"]["density"]
    d_mean = 2.0 * float(np.sum(np.asarray(number_fractions) * np.asarray(radii)))
    stresses = [float(s) for s in c["stresses"]]
    top = max(stresses)
    overlap = mean_overlap_over_radius(top, youngs)
    warnings = []
    if overlap > OVERLAP_REFUSE:
        need = overlap / OVERLAP_WARN * youngs
        raise SievepackError(
            f"{src}: consolidation.stresses: at {top:.4g} Pa the linear law with E = {youngs:.4g} Pa presses the mean "
            f"contact {100 * overlap:.2g} % of its radius, over the {100 * OVERLAP_REFUSE:g} % sievepack accepts (a "
            f"sphere that deep in its neighbours is no longer a grain): raise material.youngs_modulus (or "
            f"material.stiffness_scale) to about {need:.2g} Pa for 1 %")
    if overlap > OVERLAP_WARN:
        warnings.append(f"consolidation.stresses: at {top:.4g} Pa the mean contact overlaps {100 * overlap:.2g} % of its "
                        f"radius (over {100 * OVERLAP_WARN:g} %): the packing's stiffness is the springs', not the "
                        f"grains'; raise material.youngs_modulus or material.stiffness_scale for less")
    given_rate = c["strain_rate"]
    levels = []
    previous = None
    for i, stress in enumerate(stresses, start=1):
        if given_rate is not None:
            rate = given_rate
        else:
            rate = strain_rate_for(c["inertial_number"], d_mean, density, stress)
        levels.append({
            "index": i, "stress": stress, "tolerance_pa": c["tolerance"] * stress,
            "unloading": previous is not None and stress < previous,
            "strain_rate": rate, "inertial_number": inertial_number(rate, d_mean, density, stress),
            "max_checks": int(math.ceil(c["max_steps"] / c["check_every"])),
        })
        previous = stress
    worst = max(levels, key=lambda lv: lv["inertial_number"])
    if worst["inertial_number"] > QUASI_STATIC_I * (1 + 1e-9):  # the default itself is not warned about
        asked = (f"consolidation.strain_rate = {given_rate:g} 1/s gives" if given_rate is not None
                 else f"consolidation.inertial_number = {c['inertial_number']:g} is")
        warnings.append(f"{asked} an inertial number of {worst['inertial_number']:.2g} at {worst['stress']:.4g} Pa, over "
                        f"{QUASI_STATIC_I:g}: not quasi-static (the bed is loaded faster than it rearranges); lower it")
    gravity = c["gravity"] if c["gravity"] is not None else c["mode"] == "oedometric"
    return {"max_falling": max(3, math.ceil(MAX_FALLING_FRACTION * n)),
        "mode": c["mode"], "gravity": gravity, "levels": levels, "window": c["window"],
        "check_every": c["check_every"], "tolerance": c["tolerance"], "gain": GAIN,
        "affine_modulus": AFFINE_MODULUS_E * youngs, "d_mean": d_mean,
        "overlap_estimate": overlap, "warnings": warnings,
        # the lateral boundaries a level servo-controls: a periodic box's sides, a walled box's walls
        "lateral": "servo" if c["mode"] == "isotropic" else "held",
        "walls": "periodic" if periodic else "walls",
    }

"""A consolidated run's levels (levels/NN/): what each holds, read from its dumps and the deck's markers.

I/O and assembly only; the maths is postproc.stress (Love-Weber, K0, C_c) and postproc.analyze's
specimen metrics (the core box, its porosity and interval, coordination, fabric). The keys are
defined in docs/metrics.md, Consolidation.
"""
from __future__ import annotations

import math
from pathlib import Path

import numpy as np

from postproc import stress as S
from postproc.dumps import check_spheres, last_frame, read_contacts
from postproc.errors import PostprocError
from postproc.logparse import LogSummary

# A core box's Love-Weber sigma_zz and the lid's plus the weight above the box's middle agree within
# this at equilibrium (docs/consolidation.md, Two measures of the stress); beyond it the report warns.
AGREEMENT_WARN = 0.05


def _level_specimen(level_dir: Path, periodic: bool):
    """The level's metrics (postproc.analyze.specimen_metrics), its atoms and contacts."""
    # a level is measured as the run's final specimen is; imported here, since postproc.analyze imports this module
    from postproc.analyze import specimen_metrics
    atoms = check_spheres(last_frame(level_dir / "atoms.dump"), level_dir / "atoms.dump")
    contacts = read_contacts(level_dir / "contacts.dump", atoms)
    footprint = (tuple(float(v) for v in atoms.box[0]), tuple(float(v) for v in atoms.box[1]))
    metrics, _ = specimen_metrics(atoms, footprint, 0.0, periodic, contacts, None)
    return metrics, atoms, contacts, footprint


def core_stress(atoms, contacts, core, footprint, periodic: bool) -> dict:
    """Love-Weber over the contacts whose midpoint lies in the core box (periodic sides wrapped into the period)."""
    x1 = np.column_stack([contacts["x1"], contacts["y1"], contacts["z1"]])
    x2 = np.column_stack([contacts["x2"], contacts["y2"], contacts["z2"]])
    mid = 0.5 * (x1 + x2)
    if periodic:
        for axis in (0, 1):
            lo, hi = footprint[axis]
            mid[:, axis] = lo + np.mod(mid[:, axis] - lo, hi - lo)
    forces = np.column_stack([contacts["fx"], contacts["fy"], contacts["fz"]])
    return S.love_weber(forces, x1 - x2, mid, core)


def _overlaps(atoms, contacts) -> dict:
    ids = atoms["id"].astype(np.int64)
    index = np.full(int(ids.max()) + 1, -1, dtype=np.int64)
    index[ids] = np.arange(len(ids))
    r = atoms["radius"]
    r1, r2 = r[index[contacts["id1"].astype(np.int64)]], r[index[contacts["id2"].astype(np.int64)]]
    return S.overlaps_over_radius(r1 + r2 - contacts["delta"], r1, r2)


def _rates(checks: list, start: tuple | None, dt: float) -> tuple[float | None, float | None]:
    """The boundaries' largest strain rate over one check interval and their mean over the level (1/s), from the
    lid's height and the box's sides at each check (the level's start first)."""
    pts = ([(start[0], start[3], start[1], start[2])] if start else []) + [(c[0], c[5], c[6], c[7]) for c in checks]
    peak, total, span = 0.0, 0.0, 0
    for (s0, h0, x0, y0), (s1, h1, x1, y1) in zip(pts, pts[1:]):
        steps = s1 - s0
        if steps <= 0 or h0 <= 0:
            continue
        strain = max(abs(h1 - h0) / h0, abs(x1 - x0) / x0, abs(y1 - y0) / y0)
        peak = max(peak, strain / (steps * dt))
        total += strain
        span += steps
    if span == 0:
        return None, None
    return peak, total / (span * dt)


def level_record(index: int, level_dir: Path, plan: dict, summary: LogSummary, gravity: bool,
                 walls: dict | None) -> dict:
    """One level's record for metrics.json (index 0: the deposited specimen, before any load)."""
    c = plan["consolidation"]
    periodic = plan["periodic"]
    if not (level_dir / "atoms.dump").exists():
        raise PostprocError(f"{level_dir}: no atoms.dump; the level was not saved (the run stopped before it)")
    m, atoms, contacts, footprint = _level_specimen(level_dir, periodic)
    area = (footprint[0][1] - footprint[0][0]) * (footprint[1][1] - footprint[1][0])
    rec: dict = {"level": index}
    core = m.get("core_box_m")
    if core is not None:
        rec["stress_core"] = core_stress(atoms, contacts, core, footprint, periodic)
        rec["core_box_m"] = core
    else:
        rec["stress_core"] = None
        rec["stress_core_note"] = f"no core box: {m.get('core_box_note')}"
    n = m.get("porosity_bulk")
    rec["porosity_bulk"] = n
    rec["porosity_bulk_uncertainty"] = m.get("porosity_bulk_uncertainty")
    rec["void_ratio"] = None if n is None else n / (1.0 - n)
    if n is None:
        rec["void_ratio_note"] = m.get("porosity_bulk_note")
    saved = summary.level_saved.get(index)
    lid = saved[3] if saved and index > 0 else float(np.max(atoms["z"] + atoms["radius"]))
    rec["specimen_height_m"] = lid
    rec["void_ratio_specimen"] = area * lid / m["solid_volume_m3"] - 1.0
    rec["coordination"] = m.get("coordination_mean")
    rec["fabric"] = m.get("fabric_core")
    rec["overlap_over_radius"] = _overlaps(atoms, contacts)
    rec["k0"] = S.k0(rec["stress_core"]) if rec["stress_core"] else None
    rec["solid_fraction_core"] = (m.get("order") or {}).get("solid_fraction_core")
    rec["spheres_without_contact"] = m.get("spheres_without_contact")
    if index == 0:
        rec["stress_boundary"] = None
        rec["stress_boundary_note"] = "the deposited specimen has no lid yet: the floor carries its weight alone"
        return rec
    lv = c["levels"][index - 1]
    checks = summary.level_checks.get(index, [])
    rec["target_stress"] = lv["stress"]
    rec["unloading"] = lv["unloading"]
    rec["stable"] = bool(summary.level_reached.get(index, False))
    if checks:
        last = checks[-1]
        rec["stress_boundary"] = {"xx": last[3], "yy": last[4], "zz": last[2]}
        rec["stability_ratio"] = last[1]
        # under gravity the spheres touching nothing at the last check: fines a load freed, still falling
        rec["spheres_falling"] = last[8] if gravity else None
    else:
        rec["stress_boundary"] = None
        rec["stress_boundary_note"] = "no check was printed for this level"
    previous = summary.level_saved.get(index - 1)
    rec["steps"] = (saved[0] - previous[0]) if saved and previous else None
    rec["wall_s"] = (walls or {}).get(index)
    peak, mean = _rates(checks, previous, plan["dt"])
    rho = float(plan["density"])
    rec["strain_rate_max"] = peak
    rec["inertial_number"] = None if peak is None else S.inertial_number(peak, c["d_mean"], rho, lv["stress"])
    rec["inertial_number_mean"] = None if mean is None else S.inertial_number(mean, c["d_mean"], rho, lv["stress"])
    if rec["stress_core"] and rec["stress_boundary"]:
        # the lid's mean plus the weight above the core's middle: in a periodic cell the vertical stress is the
        # same across the footprint; in a walled box it is not (a rigid lid presses the denser middle harder than
        # the looser layers along the walls: on a 10 d_max box 31.6 kPa over the core's footprint where the whole
        # lid read 20), so the lid's stress over the core's footprint is kept beside it
        zmid = 0.5 * (core[2][0] + core[2][1])
        weight = S.weight_above(atoms["z"], atoms["radius"], rho, zmid, area) if gravity else 0.0
        expected = rec["stress_boundary"]["zz"] + weight
        rec["stress_lid_over_core_zz"] = S.lid_stress_over(atoms["x"], atoms["y"], atoms["z"], atoms["radius"],
                                                           float(plan["youngs_effective"]), lid,
                                                           (tuple(core[0]), tuple(core[1])))
        rec["stress_core_expected_zz"] = expected
        rec["weight_above_core_middle"] = weight
        rec["stress_agreement_zz"] = rec["stress_core"]["zz"] / expected - 1.0 if expected > 0 else None
    return rec


def consolidation_section(run_dir: Path, plan: dict, summary: LogSummary, walls: dict | None = None) -> dict:
    """metrics.json's ``consolidation``: the deposited state and every level saved, with C_c between them."""
    c = plan["consolidation"]
    gravity = bool(c["gravity"])
    out = {"mode": c["mode"], "gravity": gravity, "sides": "periodic" if plan["periodic"] else "walls",
           "max_falling": c.get("max_falling"), "tolerance": c["tolerance"], "window": c["window"],
           "overlap_estimate": c["overlap_estimate"]}
    levels_dir = Path(run_dir) / "levels"
    out["deposited"] = level_record(0, levels_dir / "00", plan, summary, gravity, walls)
    out["levels"] = [level_record(i, levels_dir / f"{i:02d}", plan, summary, gravity, walls)
                     for i in sorted(k for k in summary.level_saved if k > 0)]
    states = [out["deposited"]] + out["levels"]
    stresses = [effective_stress(s, c["mode"]) for s in states]
    ratios = [s.get("void_ratio") for s in states]
    indices = S.compression_indices(stresses, ratios)
    for state, value in zip(out["levels"], indices):
        state["compression_index"] = value
        state["compression_index_note"] = "swelling index C_s (unloading)" if state.get("unloading") else None
    missing = len(c["levels"]) - len(out["levels"])
    if missing:
        out["note"] = f"{missing} of {len(c['levels'])} levels were not saved (the run stopped before them)"
    return out


def effective_stress(state: dict, mode: str) -> float | None:
    """The stress a level's void ratio is drawn against (Pa): the core's sigma_zz (oedometric) or its mean stress."""
    core = state.get("stress_core")
    if not core:
        return None
    value = core["zz"] if mode == "oedometric" else S.mean_stress(core)
    return value if value > 0 and math.isfinite(value) else None

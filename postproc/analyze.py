"""`sievepack analyze`: read a run directory (or a sphere CSV), compute every metric, write metrics.json and plots.

This module does the I/O; the maths is in postproc.metrics and postproc.geometry.
"""
from __future__ import annotations

import json
import math
from pathlib import Path

import numpy as np

from gsd.classify import classify, specimen_grading, table_grading
from gsd.grading import grading_metrics
from gsd.table import table_from_records
from postproc import metrics as M
from postproc import scatter as S
from postproc.order import NEIGHBOUR_FACTOR, order_metrics
from postproc.pairs import pairs_within
from postproc.dumps import DumpError, Frame, check_spheres, last_frame, read_contacts, read_spheres_csv
from postproc.vtk import write_specimen_vtk
from postproc.consolidation import consolidation_section
from postproc.errors import PostprocError
from postproc.logparse import histogram_peak, parse_log, run_output_text
from postproc.report import report_markdown
from postproc.voronoi import start_local_porosity


def _periodic_delta(d, lengths):
    if lengths is None:
        return d
    d = d.copy()
    d[:, :2] -= np.round(d[:, :2] / np.asarray(lengths)) * np.asarray(lengths)
    return d


# A core box holding less than a cube of the largest diameter is one or two coarse grains and their
# pores: its porosity swings by tenths with a grain in or out (Table 2 x20 walled 4.4 d_max wide:
# a 0.44 x 0.44 x 0.7 d_max core read 0.27 where periodic cells read 0.33), so it is no bulk value.
CORE_MIN_VOLUME_DMAX3 = 1.0


def specimen_metrics(frame: Frame, footprint, z0=0.0, periodic=False, contacts: Frame | None = None,
                     plan: dict | None = None, rdf_dr=0.001, tolerance=M.CONTACT_TOLERANCE) -> tuple[dict, dict]:
    """All metrics of one specimen. Returns (metrics for metrics.json, arrays for the plots)."""
    x, y, z, r = frame["x"], frame["y"], frame["z"], frame["radius"]
    n = len(r)
    pos = np.column_stack([x, y, z])
    d_mean, d_max = 2 * r.mean(), 2 * r.max()
    (x0, x1), (y0, y1) = footprint
    out: dict = {"n_particles": int(n), "d_mean_m": float(d_mean), "footprint_m": [[x0, x1], [y0, y1]],
                 "floor_z_m": z0, "solid_volume_m3": float(np.sum(M.sphere_volume(r)))}

    # the fine-grid surface (tops) is the bed's height: it sets the core box and the depth; Eq. 15 as the
    # paper reads is the columns' (porosity_paper), the other surfaces kept under their own names
    por = {}
    h_tops = M.surface_height(x, y, z, r, footprint, z0, "tops")
    for surface in M.SURFACES:
        p, h = M.porosity_paper(x, y, z, r, footprint, z0, surface)
        note = M.eq15_not_applicable(p, h_tops, d_max)
        por[surface] = {"porosity": None, "h_ave_m": h, "note": note} if note else {"porosity": p, "h_ave_m": h}
    out["porosity_paper"] = por["columns"]["porosity"]
    if por["columns"].get("note"):
        out["porosity_paper_note"] = por["columns"]["note"]
    out["h_ave_m"] = h_tops
    out["bed_depth_dmax"] = float(out["h_ave_m"] / d_max)
    out["porosity_by_surface"] = por
    margin = 2.0 * d_max
    core = M.core_box(footprint if not periodic else ((x0 - 1e9, x1 + 1e9), (y0 - 1e9, y1 + 1e9)), z0,
                      out["h_ave_m"], margin)
    if periodic and core is not None:
        core = ((x0, x1), (y0, y1), core[2])
    volume = float(np.prod([hi - lo for lo, hi in core])) / d_max ** 3 if core is not None else None
    small_core = volume is not None and volume < CORE_MIN_VOLUME_DMAX3
    if small_core:
        core = None
    if core is not None:
        out["core_box_m"] = [list(b) for b in core]
    else:
        out["core_box_note"] = (
            f"the box 2 d_max clear of walls, floor and surface holds {volume:.2g} d_max^3, under "
            f"{CORE_MIN_VOLUME_DMAX3:g}: one or two grains and their pores, not the bed (walls need a footprint over "
            "6 d_max wide for a core of 2 d_max, periodic sides none)" if small_core else
            f"bed too thin for a measurement box {margin:.3g} m (2 d_max) clear of walls, "
            f"floor and surface (h_ave {out['h_ave_m']:.3g} m = {out['bed_depth_dmax']:.2g} d_max; "
            f"it needs more than 4 d_max)")
    # the tessellation (on processes of its own for a large bed) begins first and runs beside the rest
    voronoi = start_voronoi_section(pos, r, out, periodic)
    arrays: dict = {}
    try:
        _bulk_metrics(out, x, y, z, r, footprint, core, periodic, d_mean, d_max)
        _seed_scatter(out, periodic, r, core, d_max)
        _structure_metrics(out, arrays, frame, footprint, z0, periodic, contacts, plan, rdf_dr, tolerance)
    finally:
        out["voronoi"] = voronoi()  # waited for even when a metric fails, so no process is left behind
    return out, arrays


def _bulk_metrics(out, x, y, z, r, footprint, core, periodic, d_mean, d_max) -> None:
    """The core box's porosity and its interval (into ``out``), or why there is none."""
    if core is None:
        out["porosity_core"] = None
        out["porosity_bulk"] = None
        out["porosity_bulk_note"] = f"no bulk value: {out['core_box_note']}"
        out["porosity_bulk_uncertainty"] = None
        out["porosity_bulk_uncertainty_note"] = out["porosity_bulk_note"]
        return
    spheres = M.periodic_images(x, y, z, r, footprint) if periodic else (x, y, z, r)
    out["porosity_core"] = M.porosity_in_box(*spheres, core)
    out["porosity_bulk"] = out["porosity_core"]
    out["porosity_bulk_source"] = "core box"
    if periodic:  # the core box is the whole period wide (above): its error is read from slabs of it
        unc = M.slab_porosity_uncertainty(z, r, core, d_max)
    else:
        unc = M.porosity_uncertainty(*spheres, core, d_mean, d_max)
    out["porosity_bulk_interval_method"] = "slabs" if periodic else "blocks"
    out["porosity_bulk_uncertainty"] = unc["half_width"]
    out["porosity_bulk_standard_error"] = unc["standard_error"]
    out["porosity_bulk_blocks"] = unc["blocks"]
    out["porosity_bulk_block_grids"] = unc["grids"]
    out["porosity_bulk_block_exponent"] = unc["exponent"]
    if unc["note"]:
        out["porosity_bulk_uncertainty_note"] = unc["note"]


LIKE_SPECIMENS = Path(__file__).with_name("like-specimens.json")  # written by the interval study


def _seed_scatter(out, periodic, r, core, d_max) -> None:
    """The seed scatter of the studied specimen most like this one (into ``out``): what one run's own interval
    does not know to a factor of 2 (postproc.scatter)."""
    if out.get("porosity_bulk") is None:
        return
    kind = S.specimen_kind(periodic, r)
    rows = json.loads(LIKE_SPECIMENS.read_text())["specimens"] if LIKE_SPECIMENS.exists() else []
    row = S.like_specimen(kind, (core[2][1] - core[2][0]) / d_max, rows,
                          min(core[0][1] - core[0][0], core[1][1] - core[1][0]) / d_max)
    out["porosity_bulk_seed_scatter"] = S.seed_scatter(row) if row else None
    if row is None:
        out["porosity_bulk_seed_scatter_note"] = (f"no {kind['grading']} specimen with {kind['sides']} sides in the "
                                                  "interval study (docs/interval.md): run seeds of this scene for "
                                                  "its scatter (sievepack study)")


def _eq15_landed(out, x, y, z, r, footprint, z0, flying) -> None:
    """Eq. 15 as the paper reads it, with the columns' tops of the spheres not in flight (into ``out``).

    A sphere in flight lifts its column's top by its height above the bed: on the ratio study's 2:4 mix,
    16-25 small spheres still bouncing at the S_c stop read 0.08-0.11 looser than the landed bed. The solid
    volume and the columns (EQ15_COLUMN_D mean diameters of all spheres) are porosity_paper's."""
    if out.get("porosity_paper") is None:
        out["porosity_paper_landed"] = None
        out["porosity_paper_landed_note"] = out.get("porosity_paper_note") or "Eq. 15 not applicable"
        return
    kept = ~flying
    h = M.surface_height(x[kept], y[kept], z[kept], r[kept], footprint, z0, "columns",
                         cell=M.EQ15_COLUMN_D * 2.0 * float(np.mean(r)))
    area = float(np.prod([hi - lo for lo, hi in footprint]))
    out["porosity_paper_landed"] = 1.0 - out["solid_volume_m3"] / (h * area)


def _structure_metrics(out, arrays, frame, footprint, z0, periodic, contacts, plan, rdf_dr, tolerance) -> None:
    """The metrics after the core box: bond order, profile, contacts, fabric, RDF, S_c (into ``out``, ``arrays``)."""
    x, y, z, r = frame["x"], frame["y"], frame["z"], frame["radius"]
    n = len(r)
    pos = np.column_stack([x, y, z])
    d_mean = 2 * r.mean()
    (x0, x1), (y0, y1) = footprint
    lengths = (x1 - x0, y1 - y0) if periodic else None
    core = out.get("core_box_m")
    # one neighbour search serves both: the bond order's 1.2 (r_i + r_j) holds every geometric contact
    near = pairs_within(pos, r, NEIGHBOUR_FACTOR, lengths)
    out["order"] = order_metrics(pos, r, core, lengths, no_core_reason=out.get("core_box_note"), pairs=near)
    zc, prof = M.porosity_profile(z, r, footprint, z0, z0 + float(np.max(z + r)), d_mean / 2)
    arrays.update({"profile_z": zc, "profile_porosity": prof, "diameters": 2 * r})
    out["porosity_profile"] = {"z_m": zc.tolist(), "porosity": prof.tolist(), "dz_m": float(zc[1] - zc[0]) if len(zc) > 1 else d_mean / 2}

    wall_n, wall_delta = M.wall_contacts(x, y, z, r, footprint, z0, periodic, tolerance)
    geo_pairs = M.contacts_among(near, r, tolerance)
    geo, _ = M.coordination(n, geo_pairs, wall_n)
    out["coordination_geometric"] = {**geo, "tolerance": tolerance}
    if contacts is not None and "id" in frame.columns:
        index = np.full(int(frame["id"].max()) + 1, -1)
        index[frame["id"].astype(int)] = np.arange(n)
        pairs = np.column_stack([index[contacts["id1"].astype(int)], index[contacts["id2"].astype(int)]])
        if np.any(pairs < 0):
            raise PostprocError("contact dump names sphere ids that are not in the atom dump")
        coord, zw = M.coordination(n, pairs, wall_n)
        normals = _periodic_delta(np.column_stack([contacts["x2"] - contacts["x1"], contacts["y2"] - contacts["y1"],
                                                   contacts["z2"] - contacts["z1"]]), lengths)
        first = np.column_stack([contacts["x1"], contacts["y1"], contacts["z1"]])
        out["coordination_source"] = "contact dump"
    else:
        coord, zw = M.coordination(n, geo_pairs, wall_n)
        normals = _periodic_delta(pos[geo_pairs[:, 1]] - pos[geo_pairs[:, 0]], lengths)
        first = pos[geo_pairs[:, 0]]
        out["coordination_source"] = "geometry"
    out.update(coord)
    out.update(M.rattlers_by_class(zw, r, frame["type"] if frame.has("type") else None))
    arrays["z_per_sphere"] = zw
    # Under gravity a sphere at rest touches something: one with no contact at all is bouncing,
    # in flight above the bed or rattling in a cage of its neighbours.
    out["spheres_without_contact"] = int(np.sum(zw == 0))
    # One whose bottom is above the mean top surface is in flight; one below it is caged in a pore.
    flying = (zw == 0) & (z - r > z0 + out["h_ave_m"])
    out["spheres_in_flight"] = int(np.sum(flying))
    out["in_flight_mass_fraction"] = float(np.sum(r[flying] ** 3) / np.sum(r ** 3)) if n else 0.0
    _eq15_landed(out, x, y, z, r, footprint, z0, flying)
    out["fabric"] = M.fabric_tensor(normals)
    out["fabric_core"] = _fabric_core(normals, first + 0.5 * normals, core, periodic, out.get("core_box_note"))
    top = z0 + out["h_ave_m"]
    g = M.rdf(pos, r, footprint, z0, top, dr=rdf_dr, periodic=periodic)
    out["rdf_peaks"] = g["peaks"]
    out["rdf"] = {k: g[k] for k in ("dr_m", "d_mean_m", "n_refs")}
    arrays["rdf"] = g

    if plan is not None and contacts is not None and frame.has("fx", "fy", "fz"):
        # the deck counts a wall contact at strictly positive overlap, so S_c is recomputed that way
        deck_n, _ = M.wall_contacts(x, y, z, r, footprint, z0, periodic)
        out["stability_ratio_recomputed"] = recompute_stability(frame, contacts, plan, deck_n, wall_delta)


def _fabric_core(normals, midpoints, core, periodic, no_core_reason) -> dict:
    """Eq. 14 over the contacts whose midpoint lies in the core box: the fabric away from the walls' layers.

    Beside a flat wall the spheres stand in a layer whose contacts lie in the wall's plane: on the count
    study's 1 x 0.3 m box those within 1 d_max of the two long walls read F_xx - F_yy = +0.09, which lifts the
    whole bed's anisotropy_horizontal to 0.02 where its core reads under 0.01. A periodic cell's core box is
    the whole period wide, so there only the floor and surface layers are left out."""
    if core is None:
        return {**M.fabric_tensor([]), "note": f"no core box: {no_core_reason}"}
    (bx, by, bz) = core
    inside = (midpoints[:, 2] >= bz[0]) & (midpoints[:, 2] <= bz[1])
    if not periodic:
        inside &= ((midpoints[:, 0] >= bx[0]) & (midpoints[:, 0] <= bx[1])
                   & (midpoints[:, 1] >= by[0]) & (midpoints[:, 1] <= by[1]))
    return M.fabric_tensor(normals[inside])


VORONOI_MIN_CORE_DMAX = 2.0  # the thinnest core box (in largest diameters) whose cells are a bulk measure


def start_voronoi_section(pos, r, metrics: dict, periodic: bool):
    """Local porosity from the radical Voronoi tessellation (postproc.voronoi), over the core box.

    Begun, not finished: returns a function that gives the section, so that a large bed's
    tessellation runs beside the other metrics.
    """
    core = metrics.get("core_box_m")
    if core is None:
        note = f"no core box: {metrics['core_box_note']}" if metrics.get("core_box_note") else \
            "no core box (bed too thin), so no cell is clear of the walls and the surface"
        return lambda: {"note": note}
    d_max = 2 * float(np.max(r))
    thinnest = min(hi - lo for lo, hi in core)
    if thinnest < VORONOI_MIN_CORE_DMAX * d_max:
        # Cells are chosen by their sphere's centre: in a slab thinner than two coarse grains most
        # coarse grains crossing it have their centre outside, so the chosen cells are the fines'
        # and their porosity is not the bed's (Table 2 x20 in a 0.7 d_max core: 0.45 against 0.33).
        note = (f"the core box is {thinnest / d_max:.2g} d_max thick, under {VORONOI_MIN_CORE_DMAX:g}: cells "
                "chosen by centre would leave out the coarse grains that cross it")
        return lambda: {"note": note}
    (x0, x1), (y0, y1) = metrics["footprint_m"]
    z0 = metrics["floor_z_m"]
    box = ((x0, x1), (y0, y1), (min(z0, float(np.min(pos[:, 2] - r))), float(np.max(pos[:, 2] + r))))
    try:
        pending = start_local_porosity(pos, r, box, core, periodic)
    except PostprocError as exc:
        note = str(exc)
        return lambda: {"note": note}

    def section() -> dict:
        try:
            return pending()
        except PostprocError as exc:
            return {"note": str(exc)}
    return section


def recompute_stability(frame: Frame, contacts: Frame, plan: dict, wall_n, wall_delta) -> float:
    """S_c from the dumps, with the deck's own definitions (see templates/common/stability_ratio.lmp.j2).

    Wall forces are each sphere's overlap with the planes times its class's wall stiffness, read
    from the plan's kn matrix (last column: the wall type), as the deck computes them.
    """
    youngs = plan["youngs_effective"]
    f = np.column_stack([frame["fx"], frame["fy"], frame["fz"]])
    kn = np.asarray(plan["contact"]["kn_matrix"], float)
    wall_fn = kn[frame["type"].astype(int) - 1, plan["k"]] * wall_delta
    if plan.get("sc_pair_force") == "pair_style":  # the deck sums the pair style's normal force (spring and dashpot)
        pair_fn = np.linalg.norm(np.column_stack([contacts["fnx"], contacts["fny"], contacts["fnz"]]), axis=1)
    elif plan["contact"]["model"] == "hooke/stiffness":
        pair_fn = youngs / math.pi * contacts["area"]
    else:
        fn = np.linalg.norm(np.column_stack([contacts["fnx"], contacts["fny"], contacts["fnz"]]), axis=1)
        branch = np.linalg.norm(np.column_stack([contacts["x2"] - contacts["x1"], contacts["y2"] - contacts["y1"],
                                                 contacts["z2"] - contacts["z1"]]), axis=1)
        pair_fn = np.sum(branch * fn) / max(np.sum(branch), 1e-300) * np.ones(len(fn))
    # The deck counts pair contacts per sphere (contact/atom), which also sees pairs that first touch
    # in the final step and are not in the pair style's contact list yet (a few in 10^4); count as it does.
    n_pairs = int(round(float(np.sum(frame["c_ncon"])) / 2)) if frame.has("c_ncon") else len(contacts)
    return M.stability_ratio(f, pair_fn, wall_fn, n_pairs, int(np.sum(wall_n)), plan["sc_definition"])


def _gsd_section(diameters, plan: dict | None) -> dict:
    """Achieved grading, and against the plan's target table when it has one (read from the plan, not reloaded)."""
    sizes = (plan or {}).get("sizes", {})
    target = sizes.get("target")
    scale = sizes.get("fidelity", {}).get("size_scale", 1.0)  # classes are read at the table's own scale
    if not target:
        return {"achieved": grading_metrics(diameters),
                "classification": {"target": None, "specimen": classify(specimen_grading(diameters / scale))}}
    table = table_from_records([{"size_m": s, "passing": p} for s, p in zip(target["size_m"], target["passing_mass"])],
                               str(sizes.get("source")))
    out = {"target": grading_metrics(table), "achieved": grading_metrics(diameters / scale, table.sizes_m),
           "table": str(sizes.get("source")), "size_scale": scale,
           "classification": {"target": classify(table_grading(table)),
                              "specimen": classify(specimen_grading(diameters / scale, table))}}
    bound = (plan or {}).get("grading", {}).get("bound_at_sieves_pp")
    if bound is not None:
        # The class counts fix the specimen's grading: this is what they allow at the sieves.
        out["bound_at_sieves_pp"] = bound
    return out


def grading_deviation(gsd: dict) -> float | None:
    """Largest |achieved - target| percent passing by mass over the target's sieves, percentage points."""
    target, achieved = gsd.get("target", {}).get("sieves"), gsd.get("achieved", {}).get("sieves")
    if not target or not achieved:
        return None
    return float(max(abs(a["passing_mass"] - t["passing_mass"]) for t, a in zip(target, achieved)))


WALL_CUT_LIMIT = 0.05  # largest share of a radius that may lie beyond a wall of --box
BOX_FILL_LIMIT = 0.5  # the spheres must span at least this share of the --box footprint along x and y
PLAN_KEYS = ("box", "periodic", "k", "contact", "engine", "youngs_effective", "sc_definition")


def impact_section(run_dir: Path, plan: dict) -> dict | None:
    """The plan's head-on impact estimate and, with output.peak_overlap, the largest wall overlap measured.

    ``measured_peak_wall``: the largest overlap of any sphere with the floor or a side wall over
    that sphere's own radius, read every step (peak_overlap.txt); pair overlaps are not in it.
    """
    est = plan.get("impact")
    if est is None:
        return None
    out = {"predicted_peak": est["peak_over_r_fine"], "predicted_fine_on_support": est["fine_on_support"],
           "support": est["support"], "speed_m_s": est["speed_m_s"], "limit": est["limit"]}
    path = run_dir / "peak_overlap.txt"
    if path.exists():
        peak = histogram_peak(path.read_text(errors="replace"))
        out["measured_peak_wall"] = None if peak is None else peak[0]
        out["measured_peak_step"] = None if peak is None else peak[1]
    else:
        out["measured_peak_wall"] = None
        out["measured_peak_wall_note"] = "not measured (set output.peak_overlap = true)"
    return out


def _read_json(path: Path) -> dict:
    """A run directory's JSON file; a corrupt or partial one is a one-line error naming it."""
    try:
        out = json.loads(path.read_text())
    except json.JSONDecodeError as exc:
        raise PostprocError(f"{path}: not valid JSON (line {exc.lineno}: {exc.msg}); the run directory is damaged") from None
    except UnicodeDecodeError:
        raise PostprocError(f"{path}: not a text file; the run directory is damaged") from None
    if not isinstance(out, dict):
        raise PostprocError(f"{path}: expected a JSON object, got {type(out).__name__}")
    return out


def _upgrade_plan(plan: dict) -> dict:
    """A plan.json written before the typed plan (sievepack 0.1.0, 2026-12-15) in today's names: its runs stay
    readable. Before it the threshold was `threshold`, and only LAMMPS decks summed the pair style's force."""
    plan = dict(plan)
    if "threshold" in plan and "stability_threshold" not in plan:
        plan["stability_threshold"] = plan.pop("threshold")
    if "sc_pair_force" not in plan and "engine" in plan:
        plan["sc_pair_force"] = "pair_style" if plan["engine"] == "lammps" else "contact_law"
    return plan


def unfinished(run_dir: Path) -> str:
    """Why a run directory has no specimen, from its own files: interrupted (where and when, as the run
    noted it), stopped without a word (the last step its solver output shows), or never started."""
    try:
        manifest = json.loads((run_dir / "manifest.json").read_text())
    except (OSError, ValueError):
        manifest = {}
    stop = manifest.get("interrupted")
    if stop:
        again = ("`sievepack run --resume` continues it from its last checkpoint"
                 if any(run_dir.glob("checkpoint-*.restart")) else "run it again with --force")
        return (f"{run_dir}: the run did not finish: interrupted {stop['where']} ({stop['at']}), so it has no "
                f"specimen (atoms.dump); {again}")
    try:
        summary = parse_log((run_dir / "stdout.txt").read_text(errors="replace"))
    except OSError:
        summary = None
    if summary is None or not summary.history:
        return f"{run_dir}: the run did not finish: its solver never reported a step (no atoms.dump, no history in stdout.txt)"
    started = f", started {manifest['started']}" if "started" in manifest else ""
    return (f"{run_dir}: the run did not finish{started}: its last report is step {summary.history[-1][0]} after "
            f"{summary.batches_done} of {summary.batches_total or '?'} batches, and it wrote no atoms.dump "
            f"(stopped, killed or still running)")


def analyze_run(run_dir, json_out=None, plots=True, base: dict | None = None, trades: dict | None = None) -> dict:
    """Metrics of a finished run directory; writes metrics.json (merged with ``base``), report.md and, with
    ``plots``, the figures in plots/.

    ``trades``: what the accuracy study measured of the scene's trades (docs/accuracy-trades.json),
    quoted by the report; it is not a metric of this run and stays out of metrics.json.
    """
    run_dir = Path(run_dir)
    if not run_dir.is_dir():
        raise PostprocError(f"{run_dir}: not a run directory")
    try:
        plan = _read_json(run_dir / "plan.json")
    except FileNotFoundError:
        raise PostprocError(f"{run_dir}: no plan.json (not a sievepack run directory)") from None
    plan = _upgrade_plan(plan)
    missing = [k for k in PLAN_KEYS if k not in plan]
    if missing:
        raise PostprocError(f"{run_dir / 'plan.json'}: lacks {', '.join(missing)}; the run directory is damaged or "
                            f"not from sievepack")
    if json_out and Path(json_out).exists():
        raise PostprocError(f"{json_out}: exists already; choose another --json (results are never overwritten)")
    if not (run_dir / "atoms.dump").exists():
        raise PostprocError(unfinished(run_dir))
    atoms = check_spheres(last_frame(run_dir / "atoms.dump"), run_dir / "atoms.dump")
    contacts = read_contacts(run_dir / "contacts.dump", atoms)
    box = plan["box"]
    footprint = ((0.0, box["width"]), (0.0, box["depth"]))
    if plan.get("consolidation"):  # an isotropic level deforms a periodic box: the dump has the box it ended in
        footprint = (tuple(float(v) for v in atoms.box[0]), tuple(float(v) for v in atoms.box[1]))
    metrics, arrays = specimen_metrics(atoms, footprint, 0.0, plan["periodic"], contacts, plan)
    metrics["gsd"] = _gsd_section(2 * atoms["radius"], plan)
    metrics["grading_max_deviation_pp"] = grading_deviation(metrics["gsd"])
    if metrics["grading_max_deviation_pp"] is None:
        metrics["grading_max_deviation_pp_note"] = "no sieve table: the scene's sizes do not come from a grading curve"
    metrics["impact"] = impact_section(run_dir, plan)
    limits = (base or {}).get("dem_limits") if plan.get("e_min") is None else None
    if limits:
        metrics["density_state"] = M.density_state(metrics, limits["e_min"], limits["e_max"])
        metrics["density_state"]["relative_density_source"] = (
            f"the DEM method's limits of this soil ({limits['source']}, `sievepack limits`), not ASTM D4253/D4254")
    else:
        metrics["density_state"] = M.density_state(metrics, plan.get("e_min"), plan.get("e_max"))
    manifest = _read_json(run_dir / "manifest.json") if (run_dir / "manifest.json").exists() else None
    if plan.get("consolidation"):
        metrics["consolidation"] = _consolidation(run_dir, plan, manifest)
        # the dumps hold no lid, so S_c cannot be recomputed from them as the deck read it
        metrics["stability_ratio_recomputed"] = None
        metrics["stability_ratio_recomputed_note"] = "a consolidated specimen's lid forces are not in its dumps"
    result = dict(base or {})
    result.update(metrics)
    if result.get("target"):  # a [target] run: the request, judged against this specimen
        result["target"] = M.target_verdict(result["target"], result.get("porosity_bulk"),
                                            result.get("porosity_bulk_uncertainty"))
    result["vtk"] = str(write_specimen_vtk(run_dir / "paraview.vtk", atoms, contacts))
    out = Path(json_out) if json_out else run_dir / "metrics.json"
    own = run_dir / "metrics.json"
    if base is None and own.exists():  # a standalone analyze keeps the run's own verdict fields
        result = {**_read_json(own), **result}
    # not drawing: the report shows the figures an earlier analysis of this run drew, if any
    figures = {png.stem: png for png in sorted((run_dir / "plots").glob("*.png"))}
    if plots:
        from postproc.plots import run_plots  # matplotlib, only when there are pictures to draw
        history = None
        if (run_dir / "stdout.txt").exists():
            history = parse_log(run_output_text(run_dir)).history
        figures = run_plots(run_dir / "plots", result, arrays, history, plan, atoms, footprint, 0.0)
        result["plots"] = [str(p) for p in figures.values()]
    result["report"] = str(run_dir / "report.md")
    _write_report(run_dir / "report.md", result, plan, manifest, figures, run_dir / "paraview.vtk", trades)
    out.write_text(json.dumps(result, indent=2))
    return result


def _consolidation(run_dir: Path, plan: dict, manifest: dict | None) -> dict:
    """The consolidation section, from the levels/ the deck saved and the markers the solver printed."""
    if not (run_dir / "stdout.txt").exists():
        raise PostprocError(f"{run_dir / 'stdout.txt'}: missing; a consolidated run's levels are read from the "
                            f"solver's output")
    summary = parse_log(run_output_text(run_dir))
    walls = {int(k): v for k, v in ((manifest or {}).get("level_wall_s") or {}).items()}
    return consolidation_section(run_dir, plan, summary, walls)


def _write_report(path: Path, metrics: dict, plan, manifest, figures: dict, vtk: Path, trades=None) -> None:
    rel = {k: str(Path(p).relative_to(path.parent)) for k, p in figures.items()}
    rel["vtk"] = str(vtk.relative_to(path.parent))
    path.write_text(report_markdown(metrics, plan, manifest, rel, trades))


def _is_dump(path: Path) -> bool:
    try:
        with open(path, "rb") as fh:
            head = fh.read(16)
    except OSError:
        return False
    return head.startswith(b"ITEM: TIMESTEP") or head[:2] == b"\x1f\x8b"


def analyze_spheres(path, box=None, json_out=None, plots=True, contacts_path=None,
                    tolerance: float = M.CONTACT_TOLERANCE) -> dict:
    """Metrics of any specimen: a sphere CSV (x, y, z, r in m) or a LIGGGHTS/LAMMPS custom dump (last frame).

    ``box`` is XMIN XMAX YMIN YMAX ZMIN of the walled container; a dump's own box bounds are
    used when it is not given. ``contacts_path`` is an optional sievepack contact dump
    (dump local, CONTACT_COLUMNS); without it contacts come from geometry. Writes, beside
    ``json_out`` (default FILE.metrics.json): STEM-plots/, STEM.vtk and STEM.report.md.
    Nothing existing is overwritten.
    """
    if not (math.isfinite(tolerance) and 0.0 <= tolerance <= 0.1):
        raise PostprocError(f"--contact-tolerance {tolerance!r}: must be within 0..0.1 (a relative gap, 1e-4 by default)")
    path = Path(path)
    dump = _is_dump(path)
    frame = check_spheres(last_frame(path) if dump else read_spheres_csv(path), path)
    # a dump's own box says whether its sides are periodic; a --box given is a walled container
    periodic = box is None and dump and tuple(frame.boundary[:2]) == ("pp", "pp")
    if box is None:
        if not dump:
            raise PostprocError(f"{path}: a sphere CSV needs --box XMIN XMAX YMIN YMAX ZMIN")
        box = (*frame.box[0], *frame.box[1], frame.box[2][0])
    box = tuple(float(v) for v in box)
    xmin, xmax, ymin, ymax, zmin = box
    if not all(math.isfinite(v) for v in box):
        raise PostprocError(f"--box {list(box)}: every bound must be a finite number")
    if not (xmax > xmin and ymax > ymin):
        raise PostprocError(f"--box {list(box)}: need XMIN < XMAX and YMIN < YMAX")
    if not frame.has("radius"):
        raise PostprocError(f"{path}: the dump has no radius column (columns: {', '.join(frame.columns)})")
    footprint = ((xmin, xmax), (ymin, ymax))
    outside = (frame["x"] < xmin) | (frame["x"] > xmax) | (frame["y"] < ymin) | (frame["y"] > ymax) | (frame["z"] < zmin)
    if np.any(outside):
        k = int(np.flatnonzero(outside)[0])
        where = f"atom id {int(frame['id'][k])}" if dump and frame.has("id") else f"line {k + 2}"
        raise PostprocError(f"{path}: {where}: sphere centre outside the box {list(box)}")
    r = frame["radius"]
    # A sphere touching a wall overlaps it by a tiny fraction of its radius; one cut deeper means the
    # box is not the container (its volume would be counted outside and the porosity come out wrong).
    sides = [] if periodic else [xmin - (frame["x"] - r), (frame["x"] + r) - xmax, ymin - (frame["y"] - r),
                                 (frame["y"] + r) - ymax]
    cut = np.maximum.reduce(sides + [zmin - (frame["z"] - r)]) / r
    if np.any(cut > WALL_CUT_LIMIT):
        k = int(np.argmax(cut))
        where = f"atom id {int(frame['id'][k])}" if dump and frame.has("id") else f"line {k + 2}"
        raise PostprocError(f"{path}: {where}: the box {list(box)} cuts through this sphere ({100 * cut[k]:.0f} % of "
                            f"its radius lies outside); give the container's walls and floor as --box")
    for axis, lo, hi in (("x", xmin, xmax), ("y", ymin, ymax)):
        span = float(np.max(frame[axis] + r) - np.min(frame[axis] - r))
        if span < BOX_FILL_LIMIT * (hi - lo):
            # porosity, RDF density and the core box all divide by the footprint: a box the spheres do not
            # fill is not their container (often a unit slip: sizes in mm, box in m or the reverse)
            raise PostprocError(f"{path}: the spheres span {span:.4g} m along {axis}, under {BOX_FILL_LIMIT:g} of the "
                                f"box's {hi - lo:.4g} m; give the container's walls as --box (and check the units)")
    contacts = read_contacts(contacts_path, frame) if contacts_path else None
    if contacts is not None and not frame.has("id"):
        raise PostprocError(f"{contacts_path}: contacts name sphere ids, but {path} has no id column")
    metrics, arrays = specimen_metrics(frame, footprint, zmin, periodic, contacts, None, tolerance=tolerance)
    metrics["gsd"] = _gsd_section(2 * frame["radius"], None)
    metrics["density_state"] = M.density_state(metrics, None, None)
    metrics["source"] = str(path)
    out = Path(json_out) if json_out else path.with_suffix(".metrics.json")
    stem = out.name[:-len(".metrics.json")] if out.name.endswith(".metrics.json") else out.stem
    vtk, report, plot_dir = out.with_name(stem + ".vtk"), out.with_name(stem + ".report.md"), out.with_name(stem + "-plots")
    for target in (out, vtk, report, plot_dir):
        if target.exists():
            raise PostprocError(f"{target}: exists already; pass --json OUT to write elsewhere "
                                 f"(results are never overwritten)")
    metrics["vtk"] = str(write_specimen_vtk(vtk, frame, contacts))
    figures = {}
    if plots:
        from postproc.plots import run_plots  # matplotlib, only when there are pictures to draw
        figures = run_plots(plot_dir, metrics, arrays, None, None, frame, footprint, zmin)
        metrics["plots"] = [str(p) for p in figures.values()]
    metrics["report"] = str(report)
    _write_report(report, metrics, None, None, figures, vtk)
    out.write_text(json.dumps(metrics, indent=2))
    return metrics


__all__ = ["analyze_run", "analyze_spheres", "specimen_metrics", "DumpError"]

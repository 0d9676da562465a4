"""The one-page run report, runs/NAME/report.md: pure text from metrics.json, plan.json and manifest.json.

Every number is printed by :func:`fmt` from the same metrics.json value, and each quantity
row names its metrics.json key in backticks, so a reader (or a test) can check one against
the other. :func:`warnings_for` holds the rules of the warning box.
"""
from __future__ import annotations

import math
import re

from postproc.consolidation import AGREEMENT_WARN as CONSOLIDATION_AGREEMENT
from postproc.order import DEFINITIONS as ORDER_DEFINITIONS

# Thresholds of the warning box; each is explained where it is used.
RATTLER_WARN = 0.05
THIN_BED_DIAMETERS = 5.0
# Spheres still in flight at the stop land on the surface, above the core box. Landed, a solid mass
# fraction f changes the whole bed's porosity by less than f: under 1e-3 that is below the third
# decimal every porosity is printed to, so they are counted in the table, not warned about.
IN_FLIGHT_MASS_LIMIT = 1e-3


def fmt(x, digits: int = 4) -> str:
    """A number as the report prints it: 4 significant digits, '-' when missing."""
    if x is None or (isinstance(x, float) and not math.isfinite(x)):
        return "-"
    if isinstance(x, bool):
        return "yes" if x else "no"
    if isinstance(x, (int, str)):
        return str(x)
    return f"{x:.{digits}g}"


def headline(metrics: dict) -> str:
    """A run's one-line result, as `sievepack run` and `make demo` end: the bulk porosity with its definition, or why
    there is none (docs/metrics.md)."""
    bulk = metrics.get("porosity_bulk")
    unc = metrics.get("porosity_bulk_uncertainty")
    why = (metrics.get("porosity_bulk_uncertainty_note") or "no interval").split(": ")[0]  # its first clause
    like = metrics.get("porosity_bulk_seed_scatter") or {}
    over = f"; +- {like['half_width']:.3f} over seeds of a like specimen" if like else ""
    pm = f" +- {unc:.3f} (95 %{', this run' if like else ''}{over};" if unc is not None else \
        f" (interval n/a: {why}, docs/metrics.md, The interval{over};"
    por = (f"bulk porosity {bulk:.3f}{pm} core box 2 d_max clear of floor, walls and surface)" if bulk is not None
           else f"bulk porosity n/a ({metrics.get('porosity_bulk_note', 'no core box')})")
    coord = metrics.get("coordination_mean")
    sc = metrics.get("stability_ratio")
    out = (f"specimen: {metrics['n_particles']} spheres, {por}, mean coordination "
           + (f"{coord:.2f} (sphere pairs)" if coord is not None else "n/a (no contacts)")
           + (f", S_c {sc:.3g}" if sc is not None else ", S_c n/a (positions only: no forces)"))
    out += f", solver {metrics['wall_s']:.0f} s" if metrics.get("wall_s") is not None else ""
    flying = metrics.get("spheres_in_flight")
    if flying:  # the core box lies below the surface, so they are not in the bulk figure; say so all the same
        out += (f"; {flying} sphere(s) in flight above the bed at the stop, outside the core box "
                "(report: Warnings; stop.all_in_contact = true waits for them)")
    return out


def consolidation_lines(metrics: dict) -> list[str]:
    """One line per consolidation level for a run's last lines: its target, the lid's and the core's sigma_zz, e, K0."""
    out = []
    for lv in (metrics.get("consolidation") or {}).get("levels", []):
        b, core = lv.get("stress_boundary"), lv.get("stress_core")
        parts = [f"level {lv['level']}: target {lv['target_stress'] / 1e3:.4g} kPa",
                 f"lid {b['zz'] / 1e3:.4g} kPa" if b else "lid n/a",
                 f"core sigma_zz {core['zz'] / 1e3:.4g} kPa" if core else "core n/a",
                 f"e {lv['void_ratio']:.4f}" if lv.get("void_ratio") is not None else "e n/a",
                 f"K0 {lv['k0']:.3f}" if lv.get("k0") is not None else "K0 n/a"]
        out.append("  " + ", ".join(parts) + ("" if lv.get("stable") else " (not reached)"))
    return out


def warnings_for(metrics: dict, plan: dict | None) -> list[str]:
    """Anything odd about the run or the specimen, one sentence each."""
    out = []
    if metrics.get("stable") is False:
        out.append(metrics.get("problem") or "the run ended without reaching the stability threshold")
    if (metrics.get("target") or {}).get("problem"):
        out.append(metrics["target"]["problem"])
    ins = (plan or {}).get("ins") or {}
    if ins.get("release") == "fixed" and (plan or {}).get("n", N_BIASED_BELOW) < N_BIASED_BELOW:
        out.append(f"N {plan['n']} in the paper's fixed-height protocol: a regime the accuracy study found biased "
                   f"({N_TREND}); see 'Is the specimen big enough'")
    rattle = rattler_warning(metrics)
    if rattle:
        out.append(rattle)
    free = metrics.get("spheres_in_flight", metrics.get("spheres_without_contact"))
    flying_mass = metrics.get("in_flight_mass_fraction")
    if free and (flying_mass is None or flying_mass > IN_FLIGHT_MASS_LIMIT):
        # S_c <= threshold with one contact per sphere on average still lets a few light spheres bounce.
        out.append(f"{free} sphere(s) above the bed's surface touch nothing at the final step"
                   + (f" ({100 * flying_mass:.2g} % of the solid mass)" if flying_mass is not None else "")
                   + ": they are bouncing or in flight (the mean-based S_c stop tolerates a few light ones); "
                   "stop.all_in_contact = true waits until none is at a check")
    h, d = metrics.get("h_ave_m"), metrics.get("d_mean_m")
    if h and d and h / d < THIN_BED_DIAMETERS:
        # Below a few diameters the wall and surface layers are the whole bed: porosity then
        # depends on how the surface is defined more than on the packing.
        out.append(f"the bed is {h / d:.1f} mean diameters deep (under {THIN_BED_DIAMETERS:.0f}): porosity here "
                   "is mostly wall and surface effect, and the surface definitions disagree")
    if metrics.get("porosity_core") is None and metrics.get("core_box_note"):
        out.append(f"no core-box porosity: {metrics['core_box_note']}")
    dev, bound = metrics.get("grading_max_deviation_pp"), (metrics.get("gsd") or {}).get("bound_at_sieves_pp")
    if dev is not None and bound is not None and dev > bound + 1e-6:
        out.append(f"the grading is {dev:.3g} pp off the table at a sieve, more than the {bound:.3g} pp its class "
                   "counts allow: the specimen does not hold the spheres its plan inserted")
    cons = metrics.get("consolidation") or {}
    missed = [str(s["level"]) for s in cons.get("levels", []) if not s.get("stable")]
    if missed:
        out.append(f"consolidation level(s) {', '.join(missed)} not reached within consolidation.max_steps (stress "
                   "or S_c outside its tolerance): each is recorded as it stood")
    if cons.get("note"):
        out.append(f"consolidation: {cons['note']}")
    off = [f"{s['level']} ({100 * s['stress_agreement_zz']:+.1f} %)" for s in cons.get("levels", [])
           if s.get("stress_agreement_zz") is not None and abs(s["stress_agreement_zz"]) > CONSOLIDATION_AGREEMENT]
    if off:
        out.append(f"consolidation: the core's sigma_zz and the lid's plus the weight above disagree by more than "
                   f"{100 * CONSOLIDATION_AGREEMENT:g} % at level(s) {', '.join(off)}"
                   + ("; in a walled box the lid's stress is not the same across the footprint (see Consolidation)"
                      if cons.get("sides") == "walls" else ""))
    order = metrics.get("order") or {}
    if order.get("warning"):
        out.append(order["warning"])
    for w in metrics.get("timestep_warnings") or []:
        out.append(f"time step: {w}")
    if plan is not None and metrics.get("dt") and metrics.get("dt_critical"):
        frac = metrics["dt"] / metrics["dt_critical"]
        if frac > plan.get("dt_check_fraction", 0.2) + 1e-12:
            out.append(f"the time step is {frac:.2f} of the critical step, above the safe "
                       f"{plan.get('dt_check_fraction', 0.2)}")
    sc, sc_re = metrics.get("stability_ratio"), metrics.get("stability_ratio_recomputed")
    if sc and sc_re and abs(sc - sc_re) > 1e-6 * max(abs(sc), 1e-30) + 1e-12:
        out.append(f"S_c from the deck ({fmt(sc)}) and from the dumps ({fmt(sc_re)}) disagree")
    return out


def rattler_warning(metrics: dict) -> str | None:
    """The rattler sentence of the warning box, or None.

    A stable packing carries its load through nearly every sphere. With one size, more than
    RATTLER_WARN of the spheres with fewer than 2 contacts means a bed that is mostly a single
    layer. In a graded soil, fines loose in the pores of the coarse skeleton are physical and
    light: the warning then fires on the rattlers' share of the mass, and names the classes
    whose spheres mostly carry no load.
    """
    by_class = metrics.get("rattlers_by_class")
    number, mass = metrics.get("rattler_fraction"), metrics.get("rattler_mass_fraction")
    if not by_class or len(by_class) < 2 or mass is None:
        if number is not None and number > RATTLER_WARN:
            return (f"{100 * number:.1f} % of the spheres are rattlers (fewer than 2 contacts, walls included), "
                    f"above {100 * RATTLER_WARN:.0f} %")
        return None
    if mass <= RATTLER_WARN:
        return None
    idle = [c for c in by_class if c["rattler_fraction"] > 0.5]
    named = ", ".join(f"class {c['class']} (r {c['radius_m']:.3g} m, {100 * c['rattler_fraction']:.0f} %)" for c in idle)
    return (f"rattlers hold {100 * mass:.1f} % of the solid mass, above {100 * RATTLER_WARN:.0f} %"
            + (f"; mostly load-free: {named}" if idle else ""))


def loose_classes(metrics: dict) -> str | None:
    """A line for the Contacts section: which classes carry no load (fines in the pores), when any."""
    by_class = metrics.get("rattlers_by_class") or []
    idle = [c for c in by_class if c["rattler_fraction"] > 0.5]
    if len(by_class) < 2 or not idle:
        return None
    return ("Classes whose spheres mostly carry no load (fewer than 2 contacts): "
            + ", ".join(f"{c['class']} (r {c['radius_m']:.3g} m)" for c in idle)
            + f"; together the rattlers are {100 * metrics['rattler_mass_fraction']:.1f} % of the solid mass.")


PAPER_YOUNGS = 15e6  # Table 1


ENGINE_NAMES = {"liggghts": "LIGGGHTS", "lammps": "LAMMPS"}
MEASURE_TRADES = "`make study-accuracy` measures it"


def _measured(trade: str, measured: dict | None, engine: str = "lammps") -> str:
    """One trade's effect on the specimen as the accuracy study measured it on the scene's own engine
    (``measured``: docs/accuracy-trades.json), or why there is none and the command that measures it (a
    trade measured on the other engine is not quoted: its baseline is another law)."""
    name = ENGINE_NAMES.get(engine, engine)
    measured = measured or {}
    effects = (measured.get("trades") or {}).get(trade) or {}
    specimens = measured.get("specimens") or {}
    command = ((measured.get("commands") or {}).get(trade) or {}).get(engine)
    how = f"`{command}` measures it" if command else MEASURE_TRADES
    effect = effects.get(engine)
    if not effects:
        return f"its effect on the packing is not yet measured on {name}, this scene's engine ({how})"
    if effect is None:
        other = ", ".join(ENGINE_NAMES.get(e, e) for e in effects)
        # measured elsewhere and no command for this engine: the study has no point of it on this engine,
        # so `make study-accuracy` would not measure it either
        here = f"`{command}` measures it" if command else f"no point of studies/accuracy.toml measures it on {name}"
        return (f"its effect on the packing is measured only on {other}, not on {name}, this scene's engine "
                f"({here}; docs/accuracy.md has the other engine's rows)")
    parts = []
    for key, label, digits in (("porosity_bulk", "core porosity", 3), ("order.solid_fraction_core", "solid-like "
                               "fraction", 3), ("coordination_mean", "coordination", 2)):
        e = effect.get(key)
        if e:
            spreads = [x for x in (e["spread_default"], e["spread_point"]) if x is not None]
            spread = f"seed spread {max(spreads):.{digits}f}" if spreads else "one seed, no spread yet"
            interval = f" +- {e['interval_95']:.{digits}f} (95 %)" if e.get("interval_95") is not None else ""
            parts.append(f"{label} by {e['difference']:+.{digits}f}{interval} ({spread})")
        elif key == "porosity_bulk":
            parts.append(f"core porosity not yet measured (the point's specimen has no bulk value; {how})")
    ratio, work = effect.get("time_ratio"), effect.get("work_ratio")
    against = "against " + (f"`{effect['set']}`" if effect.get("set") else "the default scene")
    if effect.get("trading_set"):  # both points' overrides, so the reader sees which knob moved
        against = f"as `{effect['trading_set']}` {against}"
    where = specimens.get(effect.get("specimen"), "the accuracy study's specimen")
    cost = (f", for {work:.2f}x its sphere-steps ({ratio:.2f}x its wall time as recorded)" if work and ratio else
            f", for {ratio:.2f}x its wall time" if ratio else "")
    old = (f"; {effect['superseded_runs']} of its runs made by an earlier deck of the same scene, shown until "
           "rerun" if effect.get("superseded_runs") else "")
    for e in effect.get("also", []):  # the same trade measured on another specimen
        pb = e.get("porosity_bulk")
        interval = f" +- {pb['interval_95']:.3f}" if pb and pb.get("interval_95") is not None else ""
        cost += (f"; on {specimens.get(e['specimen'], e['specimen'])} ({e['seeds']} seed{'s' if e['seeds'] != 1 else ''}"
                 f"), core porosity by " + (f"{pb['difference']:+.3f}{interval}" if pb else "n/a (no bulk value)"))
    return (f"measured {against} ({effect['seeds']} seed{'s' if effect['seeds'] != 1 else ''}, on {name}, "
            f"{where}, docs/accuracy.md{old}), the trade changes " + ", ".join(parts) + cost)


PAPER_DT_FRACTION = 0.1  # Table 3's step, as a fraction of the critical one (the paper preset)
PAPER_STABILITY_RATIO = 0.01  # Eq. 10's threshold (Section 3)
PAPER_DAMPING = 0.2  # Table 1's local damping


def _beside(label: str, trade: str, measured: dict | None, engine: str) -> str:
    """"; LABEL: " and a second trade's measurement, quoted after a first one's; nothing where the study has
    not measured it on the scene's engine (the first trade's clause already says what is missing)."""
    if engine not in (measured or {}).get("trades", {}).get(trade, {}):
        return ""
    return f"; {label}: " + _measured(trade, measured, engine)


def trade_entries(scene: dict) -> list[dict]:
    """What the scene changes from the paper's material and protocol: per trade, what it does (``does``), why it
    matters (``why``), and what the accuracy study set it against (``against``: label, the trade's key in
    docs/accuracy-trades.json, the engine it is quoted on, and whether it is shown only where measured)."""
    out = []
    g, mat, ins, box, time_ = (scene.get(k, {}) for k in ("gsd", "material", "insertion", "box", "time"))
    engine = (scene.get("engine") or {}).get("name") or "lammps"
    scale = g.get("scale") or 1.0
    if scale != 1.0:
        out.append({"does": f"sizes x{scale:g} (`gsd.scale`)",
                    "why": f"the time step grows as the size and a fall's duration as its square root, so about "
                           f"{scale ** 0.5:.1f}x fewer steps than the real sizes. Under the linear law overlaps at a "
                           "given speed and the packing's geometry do not depend on size; gravity's share of the "
                           "contact force does",
                    "against": [("finer sizes", "gsd.scale", engine, False), ("finer still", "gsd.scale x5", engine, True),
                                ("the real sizes", "gsd.scale x1", engine, True)]})
    youngs = (mat.get("youngs_modulus") or PAPER_YOUNGS) * (mat.get("stiffness_scale") or 1.0)
    if abs(youngs / PAPER_YOUNGS - 1.0) > 1e-9:
        f = youngs / PAPER_YOUNGS
        out.append({"does": f"E = {youngs:.3g} Pa, {f:.3g}x the paper's 15 MPa",
                    "why": f"{f ** 0.5:.2f}x {'more' if f > 1 else 'fewer'} steps (the time step goes as 1/sqrt(E))",
                    "against": [("stiffer still", "stiffness", engine, False)]})
    fraction = time_.get("dt_fraction")
    if time_.get("dt") is None and fraction and fraction > PAPER_DT_FRACTION * (1 + 1e-9):
        x = fraction / PAPER_DT_FRACTION
        out.append({"does": f"time step {fraction:g} of the critical one (`time.dt_fraction`), {x:.3g}x the paper's "
                            f"{PAPER_DT_FRACTION:g}",
                    "why": f"{x:.3g}x fewer steps", "against": [("the paper's step", "time step", engine, False)]})
    if g.get("classes") is not None:
        out.append({"does": f"{g['classes']} size classes (`gsd.classes`), where by default the fewest classes whose "
                            "staircase is within `gsd.tolerance` of the table are taken",
                    "why": "each class one diameter, so fewer classes grade the soil in coarser steps",
                    "against": [("4 classes against the table's", "size classes", engine, False)]})
    threshold = (scene.get("stop") or {}).get("stability_ratio")
    if threshold is not None and threshold > PAPER_STABILITY_RATIO * (1 + 1e-9):
        out.append({"does": f"S_c threshold {threshold:g} (`stop.stability_ratio`), "
                            f"{threshold / PAPER_STABILITY_RATIO:.3g}x the paper's {PAPER_STABILITY_RATIO:g}",
                    "why": "the run stops earlier, on a bed still settling",
                    "against": [("0.05 against 0.01", "S_c threshold", engine, False)]})
    damping = mat.get("damping")
    if damping is not None and abs(damping - PAPER_DAMPING) > 1e-9:
        out.append({"does": f"local damping {damping:g} (`material.damping`), not the paper's {PAPER_DAMPING:g}",
                    "why": f"{'less' if damping < PAPER_DAMPING else 'more'} energy taken from each sphere's motion per "
                           "step, so falls land harder or softer and the bed settles in other times",
                    "against": [("damping 0.1", "damping", engine, False)]})
    if ins.get("release") == "above_bed":
        out.append({"does": "released on the bed (`insertion.release = above_bed`), not from the paper's fixed height",
                    "why": "short falls, gentle arrivals, fewer steps",
                    "against": [("the fixed 4 m release", "release", engine, False)]})
    if (scene.get("engine") or {}).get("name") == "liggghts" and mat.get("damping_model") == "local" \
            and mat.get("damping"):
        out.append({"does": "local damping on forces only",
                    "why": "LIGGGHTS 3.8 has no fix that damps a sphere's moment, where the paper's YADE (and LAMMPS' "
                           "`damping/cundall`) damps both, so grains roll more freely and a wide grading packs denser "
                           "(docs/physics.md, Two engines)",
                    "against": [("the full law on LAMMPS", "engine", "lammps", False)]})  # the trade is the engine
    if box.get("sides") == "periodic":
        out.append({"does": "periodic sides, where the paper has frictionless walls",
                    "why": "no wall layers, so the whole footprint is bulk, where a walled box's core keeps 2 d_max "
                           "clear of each wall (a walled box with the core of a 2.1 d_max period is 7.8x its area); but "
                           "a grain meets its own image one period away, so a narrow period is itself a trade",
                    "against": [("walls", "sides", engine, False),
                                ("a period twice as wide (4.1 d_max against 2.1)", "cell width", engine, True)]})
    return out


def _shown(comparison: tuple, measured: dict | None) -> bool:
    """A comparison the report quotes: always, or, for one marked optional, where it is measured on its engine."""
    _label, key, engine, optional = comparison
    return not optional or engine in (measured or {}).get("trades", {}).get(key, {})


def trades(scene: dict, measured: dict | None = None) -> list[str]:
    """What the scene changes from the paper's material and protocol, each with what it does to time and,
    where the accuracy study measured it (``measured``: docs/accuracy-trades.json), to the specimen."""
    entries = trade_entries(scene)
    out = [f"{e['does']}: {e['why']}" + "".join(f"; {c[0]}: " + _measured(c[1], measured, c[2])
                                                for c in e["against"] if _shown(c, measured))
           for e in entries]
    # the [consolidation] trades come before the engine's and the sides'
    at = next((i for i, e in enumerate(entries) if e["does"].startswith(("local damping on forces", "periodic sides"))),
              len(out))
    return out[:at] + consolidation_trades(scene, (measured or {}).get("consolidation")) + out[at:]


def _pm_cell(e: dict | None, digits: int) -> str:
    if not e:
        return "n/a"
    interval = f" +- {e['interval_95']:.{digits}f}" if e.get("interval_95") is not None else " (one seed)"
    return f"{e['difference']:+.{digits}f}{interval}"


def trade_table(scene: dict, measured: dict | None = None) -> list[str]:
    """"What this scene trades" as a table: a row per comparison the accuracy study made of a trade, with the
    change it makes to core porosity and coordination (95 % intervals), its seeds and its cost; then why each
    trade matters, and the [consolidation] trades."""
    entries = trade_entries(scene)
    lines = []
    if entries:
        lines += ["| the scene does | against (its setting) | specimen | core porosity (95 %) | coordination (95 %) | "
                  "seeds | sphere-steps |", "|---|---|---|---|---|---|---|"]
        for e in entries:
            first = True
            for label, key, engine, optional in (c for c in e["against"] if _shown(c, measured)):
                effect = ((measured or {}).get("trades") or {}).get(key, {}).get(engine)
                does = e["does"] if first else ""
                first = False
                if effect is None:
                    lines.append(f"| {does} | {label} | - | not measured on {ENGINE_NAMES.get(engine, engine)}: "
                                 f"{_measured(key, measured, engine)} | | | |")
                    continue
                setting = f" (`{effect['set']}`)" if effect.get("set") else ""
                work = effect.get("work_ratio")
                lines.append(f"| {does} | {label}{setting} | {effect.get('specimen', '-')} | "
                             f"{_pm_cell(effect.get('porosity_bulk'), 3)} | "
                             f"{_pm_cell(effect.get('coordination_mean'), 2)} | {effect['seeds']} | "
                             + (f"{work:.2f}x" if work else "n/a") + " |")
        lines += ["", "Each row: the scene's setting minus the other's, means over the seeds with the 95 % interval "
                  "of their difference (Welch), measured on the accuracy study's specimen named (studies/accuracy.toml); sphere-steps: the "
                  "scene's over the other's. The specimens, seed spreads, solid-like fractions and the same trades on other "
                  "specimens: docs/accuracy.md (docs/accuracy-trades.json).", "", "Why each trades:", ""]
        lines += [f"- {e['does']}: {e['why']}" for e in entries]
    cons = consolidation_trades(scene, (measured or {}).get("consolidation"))
    if cons:
        lines += ["", "The loading ([consolidation]), as the consolidation study measured it (docs/consolidation-accuracy.md):", ""]
        lines += [ln for text in cons for ln in trade_lines(text)]
    return lines


def _na_row(label: str, key: str, value, note: str | None, definition: str, units: str = "-") -> str:
    """A quantity row, or 'n/a' with the reason when the definition does not apply to this specimen."""
    if value is None and note:
        return f"| {label} | `{key}` | n/a | {units} | not applicable: {note} |"
    return _row(label, key, value, definition, units)


def _flatten(scene: dict) -> list[tuple[str, object]]:
    rows = []
    for section, values in scene.items():
        if isinstance(values, dict):
            rows += [(f"{section}.{k}", v) for k, v in values.items() if v is not None]
    return rows


def _row(label: str, key: str, value, definition: str, units: str = "-") -> str:
    return f"| {label} | `{key}` | {fmt(value)} | {units} | {definition} |"


def _get(d: dict, path: str):
    for part in path.split("."):
        if not isinstance(d, dict):
            return None
        d = d.get(part)
    return d


def report_markdown(metrics: dict, plan: dict | None, manifest: dict | None, pictures: dict,
                    measured_trades: dict | None = None) -> str:
    """The report's Markdown; ``pictures`` maps a name (section, plan, rdf, ...) to a path relative to it;
    ``measured_trades`` is docs/accuracy-trades.json, when the accuracy study has written it."""
    name = (plan or {}).get("name") or metrics.get("source") or "specimen"
    lines = [f"# Run report: {name}", ""]
    warns = warnings_for(metrics, plan)
    if warns:
        lines += ["> **Warnings**", ">"] + [f"> - {w}" for w in warns] + [""]
    else:
        lines += ["> No warnings: stable, every sphere inserted, few rattlers, a bed deep enough to measure.", ""]
    for section in (_run_section(metrics, manifest),
                    _impact_section(metrics),
                    _stability_section(metrics, pictures),
                    _porosity_section(metrics, pictures),
                    _target_section(metrics),
                    _consolidation_section(metrics, pictures),
                    _contacts_section(metrics, pictures),
                    _order_section(metrics),
                    _rdf_section(metrics, pictures),
                    _grading_section(metrics, pictures),
                    _pictures_section(pictures),
                    _scene_section(manifest, measured_trades, metrics)):
        lines += section
    return "\n".join(lines) + "\n"


def _kpa(x) -> str:
    return "-" if x is None else f"{x / 1e3:.4g}"


def _consolidation_section(metrics: dict, pictures: dict) -> list[str]:
    """The report's consolidation: per level the two stress measures, void ratio, K0, C_c, overlap, rate, cost."""
    c = metrics.get("consolidation")
    if not c:
        return []
    states = [c["deposited"]] + c["levels"]
    lines = ["", f"## Consolidation ({c['mode']}, gravity {'on' if c['gravity'] else 'off'})", "",
             "Every level's state (`consolidation.levels[i]`; the deposited specimen is `consolidation.deposited`). "
             "Stresses in kPa, compression positive: at the boundaries (`stress_boundary`: the lid's elastic force "
             "over the footprint; sideways " + ("the periodic box's pressure tensor over the specimen's volume"
                                                 if c.get("sides") == "periodic" else
                                                 "the side walls' elastic force over their wetted area") +
             ") and in the core box from the contacts (`stress_core`, Love-Weber). With gravity the core's sigma_zz "
             "should be the lid's plus the weight above the core's middle (`stress_core_expected_zz`); "
             "`stress_agreement_zz` is how far it is from it. Definitions: docs/metrics.md, Consolidation.", "",
             "| level | target | boundary zz / xx / yy | core zz / xx / yy | core vs lid + weight | e (core) | "
             "porosity (core) | K0 (core) | C_c | coordination | untouched | overlap mean / max | I (peak) | steps | wall s | "
             "reached |",
             "|---|---|---|---|---|---|---|---|---|---|---|---|---|---|---|---|"]
    for s_ in states:
        b, core = s_.get("stress_boundary"), s_.get("stress_core")
        bnd = " / ".join(_kpa(b[k]) for k in ("zz", "xx", "yy")) if b else "n/a (no lid yet)"
        cor = " / ".join(_kpa(core[k]) for k in ("zz", "xx", "yy")) if core else f"n/a ({s_.get('stress_core_note')})"
        agree = s_.get("stress_agreement_zz")
        ov = s_.get("overlap_over_radius") or {}
        unc = s_.get("porosity_bulk_uncertainty")
        name = "deposited" if s_["level"] == 0 else f"{s_['level']}{' (unloading)' if s_.get('unloading') else ''}"
        lines.append(
            f"| {name} | {_kpa(s_.get('target_stress')) if s_['level'] else '-'} | {bnd} | {cor} | "
            f"{'-' if agree is None else f'{100 * agree:+.1f} %'} | {fmt(s_.get('void_ratio'))} | "
            f"{fmt(s_.get('porosity_bulk'))}{'' if unc is None else f' +- {unc:.3f}'} | {fmt(s_.get('k0'), 3)} | "
            f"{fmt(s_.get('compression_index'), 3)} | {fmt(s_.get('coordination'), 3)} | "
            f"{fmt(s_.get('spheres_without_contact'))} | "
            f"{fmt(ov.get('mean'), 2)} / {fmt(ov.get('max'), 2)} | {fmt(s_.get('inertial_number'), 2)} | "
            f"{fmt(s_.get('steps'))} | {fmt(s_.get('wall_s'), 3)} | {fmt(s_.get('stable')) if s_['level'] else '-'} |")
    lines += ["", f"A level is reached when the boundary stress is within {100 * c['tolerance']:g} % of its target "
                  f"and S_c is under its threshold for {c['window']} checks in a row; one not reached within "
                  "consolidation.max_steps is recorded as it stands and the next begins. C_c = -(e_2 - e_1) / "
                  "log10(sigma'_2 / sigma'_1) from the level before (on an unloading step the swelling index). "
                  "Overlap: each contact's overlap over its smaller radius; the plan estimated a mean of "
                  f"{fmt(c.get('overlap_estimate'), 2)} at the highest stress. I: the boundaries' largest strain rate "
                  "over one check x d_mean x sqrt(density / target). Untouched: spheres touching no sphere and no wall in "
                  "the level's dumps; under gravity a level also waits until at most "
                  f"{c.get('max_falling', '-')} touch nothing (a load frees fines a graded skeleton held, and they trickle "
                  "down its pores unseen by S_c)."]
    if c.get("sides") == "walls":
        over = [f"{_kpa(s_.get('stress_lid_over_core_zz'))}" for s_ in c["levels"] if s_.get("stress_lid_over_core_zz")]
        lines += ["", "A walled box's vertical stress is not the same across its footprint: a rigid lid presses the "
                      "denser middle harder than the looser layers along the walls, and the load spreads with depth. The "
                      "lid's stress over the core's footprint (`stress_lid_over_core_zz`) read " + ", ".join(over)
                  + " kPa at the levels; the core's sigma_zz lies between it and the lid's mean."]
    if c.get("note"):
        lines += ["", f"Not complete: {c['note']}."]
    lines += _picture(pictures, "consolidation", "e-log sigma', K0 against sigma'_v, and the two stress measures")
    return lines


def _target_section(metrics: dict) -> list[str]:
    """The report's target density: asked, achieved, the control chosen and the calibration behind it."""
    t = metrics.get("target")
    if not t:
        return []
    unit = {"porosity": "-", "void_ratio": "-", "relative_density": "%"}[t["quantity"]]
    lines = ["", "## Target density (`[target]`)", "", "| quantity | key | value | units | definition |",
             "|---|---|---|---|---|",
             _row(f"asked: {t['quantity']}", "target.value", t["value"], "the scene's target", unit),
             _row("asked, as porosity", "target.porosity", t["porosity"], "n = e / (1 + e); e = e_max - D_r (e_max - e_min)"),
             _row("achieved porosity", "target.achieved_porosity", t.get("achieved_porosity"), "the bulk porosity above"),
             _row(f"achieved {t['quantity']}", "target.achieved", t.get("achieved"), "the same in the asked quantity", unit),
             _row("95 % half-width", "target.uncertainty", t.get("uncertainty"), "the bulk porosity's interval"),
             _row("tolerance", "target.tolerance", t["tolerance"], "allowed beyond the interval, in porosity"),
             _row("met", "target.met", t.get("met"), "abs(achieved - asked) <= half-width + tolerance (else exit 3)"),
             _row("on target", "target.on_target", t.get("on_target"), "abs(achieved - asked) <= tolerance: what a "
                  "further attempt aims at (a wide half-width alone can make a run met)"),
             _row("controls chosen by the calibration", "target.controls", ", ".join(t.get("controls") or ["-"]),
                  "the others are the scene's (target.arrival, material.deposition_friction_deg)"),
             _row("deposition friction", "target.deposition_friction_deg", t["deposition_friction_deg"],
                  "mu_dep between spheres while depositing, interpolated in the calibration; the material's own "
                  "friction restored after", "deg"),
             _row("arrival", "target.arrival", t.get("arrival", "the scene's"),
                  "how the batches arrive on the bed (docs/scenes.md, A specimen at the density you ask for)"),
             _row("rolling resistance", "target.rolling_friction", t.get("rolling_friction", 0.0),
                  "mu_r of the specimen (material.rolling_friction): chosen by the calibration when it is among the "
                  "controls, matched to the lab's e_max when the next row says so, else the scene's; it stays in the "
                  "material"),
             _row("mu_r matched to the laboratory", "target.lab_matched_rolling",
                  "no" if not t.get("lab_matched_rolling") else
                  f"{t['lab_matched_rolling']['rolling_friction']:.4g} (method's e_min "
                  f"{t['lab_matched_rolling']['method_e_min']:.3f}, e_max {t['lab_matched_rolling']['method_e_max']:.3f}; "
                  f"{t['lab_matched_rolling']['source']})",
                  "`sievepack limits --match-lab`: the mu_r whose loosest packing of this soil has the lab's e_max"),
             _row("the cell's porosity at these controls", "target.cell_porosity", t.get("cell_porosity"),
                  "interpolated on the calibration line; the full scene differs from its small cell by an offset"),
             _row("full run", "target.attempt", t.get("attempt", 1),
                  "of target.attempts; a run off by more than the tolerance is followed by one with corrected controls"),
             _row("reachable porosity, the cells", "target.reachable_porosity",
                  " - ".join(fmt(x) for x in t["reachable_porosity"]),
                  "what the calibration cells reached over the controls they tried"),
             _na_row("reachable porosity, this scene", "target.reachable_porosity_scene",
                     None if not t.get("reachable_porosity_scene") else
                     " - ".join(fmt(x) for x in t["reachable_porosity_scene"]),
                     "no bulk porosity, so no offset between the scene and its cell",
                     "the cells' range moved by this run's offset from its cell (achieved minus the cell's porosity "
                     "at these controls): what the full scene can reach"),
             _row("calibration time", "target.calibration_s", t["calibration_s"], "solver and analysis time of the "
                  "calibration runs this time (0 when all were reused)", "s"), "",
             "| calibration arrival | mu_dep (deg) | mu_r | bulk porosity | 95 % half-width | wall (s) | run |",
             "|---|---|---|---|---|---|---|"]
    lines += [f"| {p.get('arrival', 'as the scene')} | {p['deposition_friction_deg']:g} | {p.get('rolling_friction', 0.0):g} | "
              f"{fmt(p['porosity'])} | {fmt(p['uncertainty'])} | {fmt(p['wall_s'])} | {p['run_dir']} |"
              for p in t["calibration"]]
    if t.get("earlier_attempts"):
        lines += ["", "| earlier full run (kept) | mu_dep (deg) | arrival overrides | cell porosity | achieved | 95 % half-width | wall (s) |",
                  "|---|---|---|---|---|---|---|"]
        lines += [f"| {a['run_dir']} | {fmt(a['deposition_friction_deg'])} | {' '.join(a['arrival_set']) or 'the scene'} | "
                  f"{fmt(a['cell_porosity'])} | {fmt(a['achieved_porosity'])} | {fmt(a['uncertainty'])} | {fmt(a['wall_s'])} |"
                  for a in t["earlier_attempts"]]
    if t.get("problem"):
        lines += ["", f"**{t['problem']}**"]
    return lines


def _run_section(metrics: dict, manifest: dict | None) -> list[str]:
    """The report's the run: counts, steps, time step, wall time, and each phase's cost."""
    lines = []
    lines += ["## Run", "", "| quantity | key | value | units | definition |", "|---|---|---|---|---|"]
    lines += [_row("spheres in the specimen", "n_particles", metrics.get("n_particles"), "count at the end"),
              _row("stable", "stable", metrics.get("stable"), "S_c at or below the threshold before max_steps"),
              _row("steps", "steps", metrics.get("steps"), "time steps run"),
              _row("time step", "dt", metrics.get("dt"), "integration step", "s"),
              _row("critical time step", "dt_critical", metrics.get("dt_critical"),
                   "smallest of the spring, Rayleigh and Hertz time scales", "s"),
              _row("solver wall time", "wall_s", metrics.get("wall_s"), "wall-clock time of the solver run", "s"),
              _row("throughput", "particle_steps_per_s", metrics.get("particle_steps_per_s"),
                   "spheres x steps / wall time", "1/s")]
    phases = metrics.get("phases")
    if phases:
        lines += ["", "| phase | key | solver loop time (s) | steps | runs | ms per step | neighbour builds "
                      "| steps per build | dangerous builds | pair (s) | neighbour lists (s) |",
                  "|---|---|---|---|---|---|---|---|---|---|---|"]
        for name, p in phases.items():
            steps, builds = p.get("steps") or 0, p.get("neighbor_builds")
            lines.append(f"| {name} | `phases.{name}.wall_s` | {fmt(p.get('wall_s'))} | {steps} | {p.get('runs')} | "
                         f"{fmt(1e3 * p['wall_s'] / steps) if steps else '-'} | {fmt(builds)} | "
                         f"{fmt(steps / builds) if builds else '-'} | {fmt(p.get('dangerous_builds'))} | "
                         f"{fmt(p.get('pair_s'))} | {fmt(p.get('neigh_s'))} |")
        lines += ["", "Per phase, from the solver's statistics after each `run` (setup and the deck's commands "
                      "between runs excluded): loop time (s), steps, neighbour-list builds (dangerous: a sphere "
                      "moved more than half the skin between two builds, so a contact may have been missed), "
                      "and the loop time spent in pair forces and in building neighbour lists (s). Phases: "
                      "batches (the runs that create and drop the batches), landing (the wait for the last "
                      "batch), settling (the S_c checks), final (the step that writes the dumps)."]
    if manifest:
        lines += ["", f"Solver: {manifest.get('solver', '-')}, {manifest.get('np', 1)} rank(s), on "
                      f"{manifest.get('host', '-')}, started {manifest.get('started', '-')}."]
    return lines


def _impact_section(metrics: dict) -> list[str]:
    """The report's the impact check's estimate and, when measured, the peak wall overlap."""
    lines = []
    imp = metrics.get("impact")
    if imp:
        lines += ["", "## Impact", "", "| quantity | key | value | units | definition |", "|---|---|---|---|---|",
                  _row("arrival speed", "impact.speed_m_s", imp.get("speed_m_s"),
                       "free fall from the top of the insertion region to the bed", "m/s"),
                  _row("predicted peak overlap", "impact.predicted_peak", imp.get("predicted_peak"),
                       f"worst head-on impact, largest class on the smallest resting on the {imp.get('support', '-')}, "
                       "over the small radius (docs/physics.md, Impact check)"),
                  _row("limit", "impact.limit", imp.get("limit"), "insertion.impact_limit: above it the scene is refused"),
                  _na_row("measured peak wall overlap", "impact.measured_peak_wall", imp.get("measured_peak_wall"),
                          imp.get("measured_peak_wall_note"),
                          "largest sphere-wall overlap over that sphere's radius in any step (output.peak_overlap)")]
    return lines


def _stability_section(metrics: dict, pictures: dict) -> list[str]:
    """The report's S_c at the stop, recomputed, and the threshold."""
    lines = []
    lines += ["", "## Stability", "", "| quantity | key | value | units | definition |", "|---|---|---|---|---|",
              _row("S_c at the final step", "stability_ratio", metrics.get("stability_ratio"),
                   "unbalanced-force ratio, definition "
                   f"'{metrics.get('stability_definition', '-')}' (docs/physics.md, Stability)"),
              _row("S_c recomputed from the dumps", "stability_ratio_recomputed",
                   metrics.get("stability_ratio_recomputed"), "the same ratio from atoms.dump and contacts.dump"),
              _row("threshold", "stability_threshold", metrics.get("stability_threshold"), "stop when S_c is below")]
    lines += _picture(pictures, "stability", "S_c and kinetic energy against the step")
    return lines


def _interval_definition(metrics: dict) -> str:
    """How this run's interval was read, for the report's definition column."""
    how = ("1.96 standard errors, read from the spread of the core box's horizontal slabs of the whole period (2 to "
           f"{metrics.get('porosity_bulk_blocks') or '-'} of them) scaled by its fitted power law to the box's depth"
           if metrics.get("porosity_bulk_interval_method") == "slabs" else
           "1.96 standard errors, read from the spread of the core box's blocks at every grid (up to "
           f"{metrics.get('porosity_bulk_blocks') or '-'} blocks, sides from half max(d_max, 3 d_mean)) scaled by its "
           "fitted power law to one block the size of the box")
    return how + ("; sampling error only, not a bias the whole box shares; against replicate seeds one run's was good "
                  "to a factor of 2.5-6 on the studied graded and walled specimens, and off by up to 70x on a mono periodic cell "
                  "(docs/interval.md, One run's claim); docs/metrics.md, The interval")


def _scatter_definition(metrics: dict) -> str:
    """Where the like specimen's seed scatter comes from, for the report's definition column."""
    like = metrics.get("porosity_bulk_seed_scatter") or {}
    what = (f"{like['specimen']}, {like['seeds']} seeds, core {like['core_depth_dmax']:.2g} d_max deep; one run's "
            f"own interval there was good to a factor of {like['one_run_factor']:.2g}" if like.get("one_run_factor")
            else f"{like['specimen']}, {like['seeds']} seeds, core {like['core_depth_dmax']:.2g} d_max deep; its runs "
            "claim no interval" if like else "the like specimen")
    return ("how far one run falls from the mean of its scene's seeds, 95 % (t(0.975, n - 1) s sqrt(1 + 1/n), s the "
            f"seed standard deviation of {what}), the studied specimen with the same sides and kind of grading and the "
            "nearest core box (depth and width in d_max): the figure to take where a factor of 2 in the interval matters (docs/interval.md; "
            "docs/metrics.md, The interval)")


def _porosity_section(metrics: dict, pictures: dict) -> list[str]:
    """The report's every porosity with its definition, and the density state."""
    lines = []
    lines += ["", "## Porosity", "", "| quantity | key | value | units | definition |", "|---|---|---|---|---|",
              _na_row("**bulk porosity (headline)**", "porosity_bulk", metrics.get("porosity_bulk"),
                      metrics.get("porosity_bulk_note"),
                      "1 - solid fraction of the core box below (exact sphere-box volumes, periodic images "
                      "counted); docs/metrics.md, Porosity"),
              _na_row("bulk porosity, 95 % half-width", "porosity_bulk_uncertainty",
                      metrics.get("porosity_bulk_uncertainty"), metrics.get("porosity_bulk_uncertainty_note"),
                      _interval_definition(metrics)),
              _na_row("bulk porosity, 95 % half-width over seeds of a like specimen", "porosity_bulk_seed_scatter.half_width",
                      _get(metrics, "porosity_bulk_seed_scatter.half_width"),
                      metrics.get("porosity_bulk_seed_scatter_note"), _scatter_definition(metrics)),
              _na_row("Eq. 15, as the paper reads it", "porosity_paper", metrics.get("porosity_paper"),
                      metrics.get("porosity_paper_note"),
                      "1 - V_s / (h_ave A), h_ave the mean over columns about 3.3 d_mean wide of each column's "
                      "highest sphere top (postproc/metrics.py, EQ15_COLUMN_D)"),
              _na_row("Eq. 15 as the paper reads it, spheres in flight left out", "porosity_paper_landed",
                      metrics.get("porosity_paper_landed"), metrics.get("porosity_paper_landed_note"),
                      "as above, the columns' tops read without the spheres in flight (spheres_in_flight below): "
                      "the bed they would land on"),
              _na_row("Eq. 15, fine grid of sphere tops", "porosity_by_surface.tops.porosity",
                      _get(metrics, "porosity_by_surface.tops.porosity"),
                      _get(metrics, "porosity_by_surface.tops.note"),
                      "as above, h_ave the mean over a grid of columns a mean radius wide of the sphere surface "
                      "above each column's centre (the bed's height h_ave_m)"),
              _na_row("Eq. 15, surface at sphere centres", "porosity_by_surface.centres.porosity",
                      _get(metrics, "porosity_by_surface.centres.porosity"),
                      _get(metrics, "porosity_by_surface.centres.note"),
                      "as above, the surface through the centre of the highest sphere of each column"),
              _na_row("core box", "porosity_core", metrics.get("porosity_core"), metrics.get("core_box_note"),
                      "exact solid fraction of a box 2 d_max clear of walls, floor and surface"),
              _row("bed depth", "bed_depth_dmax", metrics.get("bed_depth_dmax"),
                   "h_ave (tops) over the largest diameter", "d_max"),
              _na_row("local porosity, radical Voronoi, mean", "voronoi.porosity_mean",
                      _get(metrics, "voronoi.porosity_mean"), (metrics.get("voronoi") or {}).get("note"),
                      "mean over core-box spheres of 1 - V_sphere / V_cell (LAMMPS voronoi/atom with radii)"),
              _na_row("porosity of the core spheres' cells", "voronoi.porosity_cells",
                      _get(metrics, "voronoi.porosity_cells"), (metrics.get("voronoi") or {}).get("note"),
                      "1 - sum V_sphere / sum V_cell over the core-box spheres (volume-weighted)"),
              _row("local porosity, spread", "voronoi.porosity_std", _get(metrics, "voronoi.porosity_std"),
                   "standard deviation of the per-sphere values"),
              _row("h_ave (tops)", "h_ave_m", metrics.get("h_ave_m"),
                   "the bed's height: mean surface height over the fine grid; sets the core box", "m"),
              _row("mean diameter", "d_mean_m", metrics.get("d_mean_m"), "number mean", "m")]
    lines += _picture(pictures, "porosity_profile", "porosity of horizontal slices d_mean/2 thick")
    state = metrics.get("density_state") or {}
    if state:
        lines += ["", "| porosity of | void ratio e | solid fraction | key |", "|---|---|---|---|"]
        for key in ("porosity_bulk", "porosity_core", "porosity_paper", "voronoi.porosity_cells"):
            st = state.get(key) or {}
            lines.append(f"| {key} | {fmt(st.get('void_ratio'))} | {fmt(st.get('solid_fraction'))} | "
                         f"`density_state.{key}` |")
        lines += ["", "e = n / (1 - n), solid fraction 1 - n; n/a (-) where the porosity is not applicable.",
                  "", "| quantity | key | value | units | definition |", "|---|---|---|---|---|",
                  _na_row("relative density of the bulk", "density_state.relative_density",
                          None if state.get("relative_density") is None else 100.0 * state["relative_density"],
                          state.get("relative_density_note"),
                          "D_r = (e_max - e) / (e_max - e_min), e of the core box, e_min and e_max "
                          + (f"from {state['relative_density_source']}" if state.get("relative_density_source")
                             else "from the scene")
                          + "; in percent, as target.relative_density takes it (metrics.json holds the fraction)", "%")]
    return lines


def _contacts_section(metrics: dict, pictures: dict) -> list[str]:
    """The report's coordination, rattlers (per class for a grading), flights, fabric."""
    lines = []
    lines += ["", "## Contacts", "", "| quantity | key | value | units | definition |", "|---|---|---|---|---|",
              _row("coordination number", "coordination_mean", metrics.get("coordination_mean"),
                   f"2 N_c / N, sphere pairs only (from {metrics.get('coordination_source', '-')})"),
              _row("with wall contacts", "coordination_with_walls", metrics.get("coordination_with_walls"),
                   "wall and floor contacts counted too"),
              _row("without rattlers", "coordination_no_rattlers", metrics.get("coordination_no_rattlers"),
                   "mean over spheres with at least 2 sphere contacts"),
              _row("rattler fraction", "rattler_fraction", metrics.get("rattler_fraction"),
                   "share of spheres with fewer than 2 sphere contacts"),
              _row("sphere-sphere contacts", "n_contacts", metrics.get("n_contacts"), "N_c"),
              _row("rattlers' share of the mass", "rattler_mass_fraction", metrics.get("rattler_mass_fraction"),
                   "solid volume of the spheres with fewer than 2 contacts over the total"),
              _row("spheres touching nothing", "spheres_without_contact", metrics.get("spheres_without_contact"),
                   "no sphere or wall contact at the final step: caged in a pore or in flight"),
              _row("spheres in flight", "spheres_in_flight", metrics.get("spheres_in_flight"),
                   "touching nothing, bottom above the mean top surface"),
              _row("their share of the mass", "in_flight_mass_fraction", metrics.get("in_flight_mass_fraction"),
                   f"solid volume in flight over the total; a warning above {IN_FLIGHT_MASS_LIMIT:g}")]
    loose = loose_classes(metrics)
    if loose:
        lines += ["", loose]
    if metrics.get("rattlers_by_class") and len(metrics["rattlers_by_class"]) > 1:
        lines += ["", "| class | radius (m) | spheres | rattler fraction | mass fraction |", "|---|---|---|---|---|"]
        lines += [f"| {c['class']} | {fmt(c['radius_m'])} | {c['n']} | {fmt(c['rattler_fraction'], 3)} | "
                  f"{fmt(c['mass_fraction'], 3)} |" for c in metrics["rattlers_by_class"]]
        lines += ["", "`rattlers_by_class`: per size class, the share of its spheres with fewer than 2 contacts "
                      "(walls included) and its share of the solid mass."]
    fab = metrics.get("fabric") or {}
    if fab.get("tensor") is not None:
        t = fab["tensor"]
        lines += [_row("fabric F_xx", "fabric.tensor[0][0]", t[0][0], "Eq. 14, mean n_x n_x over contacts"),
                  _row("fabric F_yy", "fabric.tensor[1][1]", t[1][1], "mean n_y n_y"),
                  _row("fabric F_zz", "fabric.tensor[2][2]", t[2][2], "mean n_z n_z (gravity axis)"),
                  _row("vertical anisotropy", "fabric.anisotropy_vertical", fab.get("anisotropy_vertical"),
                       "F_zz - (F_xx + F_yy)/2"),
                  _row("horizontal anisotropy", "fabric.anisotropy_horizontal", fab.get("anisotropy_horizontal"),
                       "abs(F_xx - F_yy)")]
    lines += _picture(pictures, "fabric", "diagonal of the fabric tensor")
    return lines


def _order_section(metrics: dict) -> list[str]:
    """The report's random or crystalline: solid-like fraction and q6."""
    lines = []
    order = metrics.get("order") or {}
    lines += ["", "## Order: random or crystalline", "", "| quantity | key | value | units | definition |",
              "|---|---|---|---|---|"]
    for key, label in (("solid_fraction_core", "solid-like, core box"), ("solid_fraction", "solid-like, all spheres"),
                       ("q6_mean_core", "mean q6, core box"), ("q6_mean", "mean q6, all spheres")):
        value = order.get(key)
        shown = _row(label, f"order.{key}", value, ORDER_DEFINITIONS[key])
        if value is None and key.endswith("_core"):
            shown = f"| {label} | `order.{key}` | n/a | - | not applicable: {order.get('core_note', 'no core box')} |"
        lines.append(shown)
    lines += ["", "A random packing reads a few percent solid-like at most (the paper's own code: about 1 % in the "
                  "core); an FCC or HCP crystal 100 %. Definitions: docs/metrics.md, \"Order\"."]
    return lines


def _rdf_section(metrics: dict, pictures: dict) -> list[str]:
    """The report's the RDF's peaks."""
    lines = []
    peaks = metrics.get("rdf_peaks") or {}
    lines += ["", "## Radial distribution function", "", "| peak | key | r / d | g |", "|---|---|---|---|"]
    for key, label in (("first", "first (contact)"), ("second_sqrt3", "second, sqrt(3) d part"),
                       ("second_2", "second, 2 d part")):
        p = peaks.get(key) or {}
        lines.append(f"| {label} | `rdf_peaks.{key}` | {fmt(p.get('r_over_d'))} | {fmt(p.get('g'))} |")
    lines += ["", "Eq. 13 with bin 0.001 m; r in mean diameters; the figure marks d, sqrt(3) d and 2 d."]
    lines += _picture(pictures, "rdf", "g(r)")
    return lines


def _grading_section(metrics: dict, pictures: dict) -> list[str]:
    """The report's the grading against the target, and the soil classes."""
    lines = []
    gsd = metrics.get("gsd") or {}
    lines += ["", "## Grading", "", "D_x read linearly in log(size) between the sieves, for target and specimen alike.", "",
              "| quantity | target | achieved | units |", "|---|---|---|---|"]
    tgt, ach = gsd.get("target") or {}, gsd.get("achieved") or {}
    for key, units in (("D10", "m"), ("D30", "m"), ("D50", "m"), ("D60", "m"), ("Cu", "-"), ("Cc", "-")):
        lines.append(f"| {key} (`gsd.achieved.{key}`) | {fmt(tgt.get(key))} | {fmt(ach.get(key))} | {units} |")
    if tgt:
        lines += ["", "| quantity | key | value | units | definition |", "|---|---|---|---|---|",
                  _row("largest error at the sieves", "grading_max_deviation_pp", metrics.get("grading_max_deviation_pp"),
                       "max over the table's sieves of abs(achieved - target) percent passing by mass", "pp"),
                  _row("what the class counts allow", "gsd.bound_at_sieves_pp", gsd.get("bound_at_sieves_pp"),
                       "the K classes' error at the sieves plus the whole-sphere error of the plan's counts "
                       "(docs/sieve-tables.md, Exact grading)", "pp")]
    cls = gsd.get("classification") or {}
    if cls:
        lines += ["", "| soil class (grading alone) | target | specimen |", "|---|---|---|"]
        tgt_c, spec_c = cls.get("target") or {}, cls.get("specimen") or {}
        for label, system, field in (("USCS (ASTM D2487)", "uscs", "symbol"), ("AASHTO (M 145)", "aashto", "group")):
            t = (tgt_c.get(system) or {}).get(field) if tgt_c else None
            sp = (spec_c.get(system) or {}).get(field)
            lines.append(f"| {label} (`gsd.classification.*.{system}.{field}`) | {t or 'n/a'} | {sp or 'n/a'} |")
        needs = [(spec_c.get(system) or {}).get("needs") for system in ("uscs", "aashto")]
        lines += ["", "Not decided by the grading: " + "; ".join(n for n in needs if n) + "." if any(needs) else
                  "The grading decides both classes."]
    if gsd.get("size_scale", 1.0) != 1.0:
        lines.append(f"\nSizes graded at the table's scale (the specimen is x{fmt(gsd['size_scale'])}).")
    lines += _picture(pictures, "gsd", "percent passing, target against the specimen")
    return lines


def _pictures_section(pictures: dict) -> list[str]:
    """The report's section and plan pictures and the ParaView file."""
    lines = []
    lines += ["", "## Pictures", ""]
    if "section" not in pictures:
        lines += ["No figures were drawn (`--no-plots`; the limits' and a target's calibration cells skip them too): "
                  "`sievepack analyze` of this run without `--no-plots` draws them."]
    lines += _picture(pictures, "section", "vertical section at mid-depth, each cut sphere at its cut radius")
    lines += _picture(pictures, "plan", "plan view of the top slab")
    if "vtk" in pictures:
        lines += ["", f"ParaView: open `{pictures['vtk']}` (spheres and contact network; see docs/command-line.md, Viewing)."]
    return lines


# The paper's fixed-height protocol against N (base scene, core porosity and solid-like core; the
# accuracy study, three seeds, LIGGGHTS) and the paper's own code (YADE 2023.02a, two seeds at N 2000).
N_TREND = "core porosity 0.342 / 0.360 / 0.366 at N 2000 / 5000 / 10000, 29 % / 3 % / 0.4 % of the core solid-like"
N_BIASED_BELOW = 5000


def size_effects(scene: dict, metrics: dict, measured: dict | None = None) -> list[str]:
    """Which of the measured size effects apply to this scene, each with what was measured (``measured``:
    docs/accuracy-trades.json, as for :func:`trades`)."""
    out = []
    box, ins, parts = (scene.get(k) or {} for k in ("box", "insertion", "particles"))
    depth, height = metrics.get("bed_depth_dmax"), metrics.get("h_ave_m")
    if box.get("sides") == "periodic" and metrics.get("footprint_m") and depth and height:
        width = min(hi - lo for lo, hi in metrics["footprint_m"]) / (height / depth)  # in d_max
        engine = (scene.get("engine") or {}).get("name") or "lammps"
        widened = ("a period twice as wide, measured on Table 2, is quoted under What this scene trades"
                   if engine in (measured or {}).get("trades", {}).get("cell width", {}) else
                   f"a wider period is not measured on {engine} (`make study-accuracy`, point demo/width0.4)")
        out.append(f"periodic cell {width:.2g} d_max wide: {widened}; under 2 d_max a cell is refused (a grain "
                   "and its own image would squeeze one sphere)")
    if ins.get("release", "fixed") == "fixed" and parts.get("count"):
        n = parts["count"]
        regime = (f"this scene's N {n} is in the regime the study found biased (under {N_BIASED_BELOW}: a thin bed "
                  "layered by its floor)" if n < N_BIASED_BELOW else f"this scene's N is {n}")
        out.append(f"N in the paper's fixed-height protocol does not converge: {N_TREND} (docs/studies.md); the "
                   "paper's own code shows the same trend (YADE: 0.345-0.353 at N 2000, 0.365 at 5000), so it is the "
                   f"protocol's property, not an engine's; {regime}")
    return out


def _consolidation_measured(measured: dict | None, variant: str) -> str:
    """One consolidation variant's measured differences (docs/consolidation-trades.json), or that it is not measured."""
    m = (measured or {}).get(variant)
    if not m or not (m.get("void_ratio") or {}).get("seeds"):
        return "not yet measured (`python -m sievepack.studies.consolidation` measures it)"
    def pm(d, digits):
        half = d.get("half_width")
        return f"{d['mean']:+.{digits}f}" + (f" +- {half:.{digits}f}" if half is not None else "")
    cost = m.get("cost")
    return (f"measured on the consolidation cell at its top level ({m['void_ratio']['seeds']} seeds, 95 %): "
            f"core void ratio {pm(m['void_ratio'], 4)}, K0 {pm(m['k0'], 3)}"
            + (f", at {cost:.2f}x the consolidation's time" if cost is not None else "")
            + " (docs/consolidation-accuracy.md)")


def consolidation_trades(scene: dict, measured: dict | None = None) -> list[str]:
    """The loading a [consolidation] scene chose, each with what the consolidation study measured it to do."""
    c = scene.get("consolidation") or {}
    if c.get("mode", "off") == "off":
        return []
    out = []
    inertial, rate = c.get("inertial_number") or 1e-3, c.get("strain_rate")
    if rate is not None:
        out.append(f"loaded at a strain rate of {rate:g} 1/s (`consolidation.strain_rate`): the level's inertial number "
                   "is in the report's Consolidation table; ten times faster than I 1e-3: "
                   + _consolidation_measured(measured, "rate-1e-2"))
    else:
        out.append(f"loaded at an inertial number of at most {inertial:g} (`consolidation.inertial_number`); ten times "
                   "faster: " + _consolidation_measured(measured, "rate-1e-2") + "; ten times slower: "
                   + _consolidation_measured(measured, "rate-1e-4"))
    out.append(f"a level is reached within {100 * (c.get('tolerance') or 0.01):g} % of its stress "
               "(`consolidation.tolerance`); 3 %: " + _consolidation_measured(measured, "tolerance-3pc"))
    out.append("the linear law's stiffness sets how far the contacts are pressed at each level (the report's "
               "overlap column); E x3: " + _consolidation_measured(measured, "stiffness-x3") + "; E x10: "
               + _consolidation_measured(measured, "stiffness-x10"))
    return out


# where a trade's text turns from what it changes to what the studies measured of it: "; LABEL: " before one of these
MEASURED_CLAUSE = re.compile(r"; ([^;:`]{2,60}): (?=measured as|measured on|its effect on the packing|not yet measured)")


def trade_lines(text: str) -> list[str]:
    """A trade as the report lists it: what it changes, then each measurement of it as a bullet of its own."""
    parts = MEASURED_CLAUSE.split(text)
    lines = [f"- {parts[0]}"]
    for label, measured in zip(parts[1::2], parts[2::2]):
        lines.append(f"  - {label}: {measured}")
    return lines


def _scene_section(manifest: dict | None, measured_trades: dict | None, metrics: dict | None = None) -> list[str]:
    """The report's what the scene trades, which size effects apply, and the scene itself."""
    lines = []
    if manifest and manifest.get("scene"):
        traded = trade_table(manifest["scene"], measured_trades)
        if traded:
            lines += ["", "## What this scene trades", ""] + traded
        effects = size_effects(manifest["scene"], metrics or {}, measured_trades)
        if effects:
            lines += ["", "## Is the specimen big enough", ""] + [f"- {t}" for t in effects]
        lines += ["", "## Scene", "", "| key | value |", "|---|---|"]
        lines += [f"| {k} | {v} |" for k, v in _flatten(manifest["scene"])]
    return lines


def _picture(pictures: dict, key: str, caption: str) -> list[str]:
    return ["", f"![{caption}]({pictures[key]})"] if key in pictures else []

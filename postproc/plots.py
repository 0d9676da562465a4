"""Matplotlib figures, drawn without a display (Agg). Each function writes one PNG and returns its path."""
from __future__ import annotations

import functools
import threading
from pathlib import Path

import matplotlib
import matplotlib.ticker

matplotlib.use("Agg")
import matplotlib.pyplot as plt  # noqa: E402
import numpy as np  # noqa: E402

from gsd.convert import RULES, convert  # noqa: E402
from gsd.curve import TargetCurve  # noqa: E402
from gsd.grading import passing_curve  # noqa: E402
from gsd.table import SieveTable, load_table  # noqa: E402
from postproc.figure_files import save_png  # noqa: E402
from postproc.pictures import plan_picture, section_picture  # noqa: E402

# pyplot and its mathtext parser are not thread-safe, and studies analyse runs in threads.
_PLOT_LOCK = threading.RLock()


def serialised(fn):
    @functools.wraps(fn)
    def wrapper(*args, **kwargs):
        with _PLOT_LOCK:
            return fn(*args, **kwargs)
    return wrapper


@serialised
def grading_plot(table: SieveTable, out: str | Path, diameters_m: np.ndarray | None = None,
                 label: str = "sample") -> Path:
    """Grading curves on a log size axis: by mass (left) and by number (right).

    The target is drawn as the table's sieve points and, between them, the continuous
    curve of each conversion rule; a sample or specimen, when given, as its own curve.
    """
    fig, (ax_m, ax_n) = plt.subplots(1, 2, figsize=(11, 4.2), sharex=True)
    lo, hi = table.d_min, table.d_max
    d = np.geomspace(lo * 0.8, hi * 1.25, 400)
    ax_m.plot(table.sizes_m * 1e3, table.passing_mass, "ks", label="target (sieves)")
    ax_m.plot(d * 1e3, TargetCurve(table, "uniform-diameter").mass_passing(d) * (1 - table.fines_percent / 100)
              + table.fines_percent, "k-", lw=0.8, label="target, uniform-diameter / paper")
    ax_m.plot(d * 1e3, TargetCurve(table, "uniform-mass").mass_passing(d) * (1 - table.fines_percent / 100)
              + table.fines_percent, "k--", lw=0.8, label="target, uniform-mass")
    styles = {"paper": ":", "uniform-diameter": "-", "uniform-mass": "--"}
    for rule in RULES:
        curve = TargetCurve(table, rule)
        if rule == "paper":
            pts = convert(table, rule)["sieves"]
            ax_n.plot([p["size_m"] * 1e3 for p in pts], [p["passing_number"] for p in pts], "k^:",
                      label="target, paper (Table 2 rule)")
        else:
            ax_n.plot(d * 1e3, curve.number_passing(d), "k" + styles[rule], lw=0.8, label=f"target, {rule}")
    if diameters_m is not None:
        pm, pn = passing_curve(diameters_m, d)
        ax_m.plot(d * 1e3, pm * (1 - table.fines_percent / 100) + table.fines_percent, "C3-", label=label)
        ax_n.plot(d * 1e3, pn, "C3-", label=label)
    for ax, what in ((ax_m, "mass"), (ax_n, "number")):
        ax.set_xscale("log")
        ax.set_xlabel("diameter (mm)")
        ax.set_ylabel(f"percent passing by {what}")
        ax.set_ylim(-2, 102)
        ax.grid(True, which="both", alpha=0.3)
        ax.legend(fontsize=7, loc="upper left" if what == "mass" else "lower right")
    ax_m.set_title(f"{Path(table.source).name}: by mass")
    ax_n.set_title("by number")
    return save_png(fig, out, 120, left=0.06, right=0.99, wspace=0.18)


def _save(fig, path: Path, **margins) -> Path:
    return save_png(fig, path, 110, **margins)


@serialised
def run_plots(out_dir: str | Path, metrics: dict, arrays: dict, history, plan, frame, footprint,
              floor_z: float) -> dict[str, Path]:
    """The specimen's figures, name -> PNG: porosity profile, RDF, fabric, grading, S_c history
    (when the log is known), and the section and plan pictures of :mod:`postproc.pictures`."""
    out_dir = Path(out_dir)
    paths = {}
    fig, ax = plt.subplots(figsize=(4.5, 5))
    ax.plot(arrays["profile_porosity"], arrays["profile_z"], "k-")
    ax.axhline(metrics["h_ave_m"], color="C1", ls="--", label=f"h_ave (tops) = {metrics['h_ave_m']:.3g} m")
    ax.set_xlabel("porosity of the slice")
    ax.set_ylabel("height z (m)")
    ax.set_xlim(0, 1)
    ax.legend(fontsize=8)
    bulk = metrics.get("porosity_bulk")
    ax.set_title("porosity profile" + (f", bulk (core box) {bulk:.3f}" if bulk is not None else ""))
    paths["porosity_profile"] = _save(fig, out_dir / "porosity_profile.png")

    g = arrays["rdf"]
    fig, ax = plt.subplots(figsize=(6, 4))
    ax.plot(g["r_over_d"], g["g"], "k-", lw=0.8)
    for mark in (1.0, np.sqrt(3), 2.0):
        ax.axvline(mark, color="C0", ls=":", lw=0.8)
    ax.axhline(1.0, color="0.6", lw=0.6)
    ax.set_xlabel("r / mean diameter")
    ax.set_ylabel("g(r)")
    ax.set_title("radial distribution (dotted: d, sqrt(3) d, 2 d)")
    paths["rdf"] = _save(fig, out_dir / "rdf.png")

    fab = metrics["fabric"]
    if fab["tensor"] is not None:
        fig, ax = plt.subplots(figsize=(4.5, 4))
        t = np.asarray(fab["tensor"])
        ax.bar(["F_xx", "F_yy", "F_zz"], np.diag(t), color=["C0", "C0", "C3"])
        ax.axhline(1 / 3, color="k", ls="--", lw=0.8, label="isotropic 1/3")
        ax.set_title(f"fabric: vertical {fab['anisotropy_vertical']:.3f}, horizontal {fab['anisotropy_horizontal']:.4f}")
        ax.legend(fontsize=8)
        paths["fabric"] = _save(fig, out_dir / "fabric.png")

    gsd = metrics.get("gsd", {})
    if "table" in gsd:
        paths["gsd"] = grading_plot(load_table(gsd["table"]), out_dir / "gsd.png",
                                    np.asarray(arrays["diameters"]) / gsd.get("size_scale", 1.0), label="specimen")
    else:
        paths["gsd"] = specimen_grading_plot(np.asarray(arrays["diameters"]), out_dir / "gsd.png")

    if history:
        h = np.asarray(history, float)
        fig, (a1, a2) = plt.subplots(2, 1, figsize=(6, 5), sharex=True)
        ok = (h[:, 4] > 0) & (h[:, 5] > 0) & (h[:, 5] < 1e29)
        a1.semilogy(h[ok, 0], h[ok, 5], "k-", lw=0.8)
        if plan is not None:
            a1.axhline(plan["stability_threshold"], color="C3", ls="--", lw=0.8, label=f"threshold {plan['stability_threshold']}")
            a1.legend(fontsize=8)
        a1.set_ylabel("S_c")
        live = h[:, 3] > 0
        a2.semilogy(h[live, 0], h[live, 3], "k-", lw=0.8)
        a2.set_ylabel("kinetic energy (J)")
        a2.set_xlabel("step")
        paths["stability"] = _save(fig, out_dir / "stability.png", right=0.94, hspace=0.12)

    if metrics.get("consolidation"):
        paths["consolidation"] = consolidation_plot(out_dir / "consolidation.png", metrics["consolidation"])

    x, y, z, r = frame["x"], frame["y"], frame["z"], frame["radius"]
    paths["section"] = Path(section_picture(out_dir / "section.png", x, y, z, r, footprint, floor_z)["path"])
    paths["plan"] = Path(plan_picture(out_dir / "plan.png", x, y, z, r, footprint, floor_z, metrics["h_ave_m"])["path"])
    return paths


@serialised
def consolidation_plot(out, section: dict) -> Path:
    """The e-log sigma' curve from the deposited state through every level (unloading dashed), K0 against
    sigma'_v, and each level's two stress measures (the boundary's against the core's)."""
    from postproc.consolidation import effective_stress  # the stress each void ratio is drawn against
    states = [section["deposited"]] + section["levels"]
    mode = section["mode"]
    pts = [(effective_stress(s, mode), s.get("void_ratio"), s.get("unloading", False)) for s in states]
    fig, (a1, a2, a3) = plt.subplots(1, 3, figsize=(14, 4.2))
    for (s1, e1, _), (s2, e2, unload) in zip(pts, pts[1:]):
        if None not in (s1, e1, s2, e2):
            a1.plot([s1 / 1e3, s2 / 1e3], [e1, e2], "k--" if unload else "k-", lw=1.0)
    for k, (s_, e, unload) in enumerate(pts):
        if s_ is not None and e is not None:
            a1.plot(s_ / 1e3, e, "o", color="C1" if k == 0 else ("C0" if not unload else "C2"), ms=5)
    a1.set_xscale("log")
    a1.set_xlabel(("sigma'_v" if mode == "oedometric" else "p'") + " in the core box (kPa)")
    a1.set_ylabel("void ratio e (core box)")
    a1.set_title("e-log sigma' (dashed: unloading; orange: deposited)", fontsize=9)
    a1.grid(True, which="both", alpha=0.3)
    k0 = [(s["stress_core"]["zz"] / 1e3, s["k0"]) for s in states if s.get("stress_core") and s.get("k0") is not None]
    if k0:
        a2.plot(*zip(*k0), "ko-", lw=0.8)
    a2.set_xscale("log")
    a2.set_xlabel("sigma'_v in the core box (kPa)")
    a2.set_ylabel("K0 (core box)")
    a2.set_title("K0 = (sigma_xx + sigma_yy) / (2 sigma_zz) against sigma'_v", fontsize=9)
    for ax in (a1, a2):
        ax.xaxis.set_minor_formatter(matplotlib.ticker.NullFormatter())  # a narrow range crowds minor labels
    a2.grid(True, which="both", alpha=0.3)
    levels = [s for s in section["levels"] if s.get("stress_boundary") and s.get("stress_core")]
    for comp, colour in (("zz", "C3"), ("xx", "C0"), ("yy", "C2")):
        a3.plot([s["stress_boundary"][comp] / 1e3 for s in levels], [s["stress_core"][comp] / 1e3 for s in levels],
                "o", color=colour, label=f"sigma_{comp}")
    if levels:
        top = max(max(s["stress_core"]["zz"], s["stress_boundary"]["zz"]) for s in levels) / 1e3 * 1.1
        a3.plot([0, top], [0, top], "k:", lw=0.8, label="equal")
    a3.set_xlabel("at the boundaries (kPa)")
    a3.set_ylabel("in the core box, Love-Weber (kPa)")
    a3.set_title("the two measures of the stress per level", fontsize=9)
    a3.legend(fontsize=7)
    a3.grid(True, alpha=0.3)
    return _save(fig, Path(out))


@serialised
def specimen_grading_plot(diameters_m: np.ndarray, out: str | Path) -> Path:
    """Percent passing by mass and by number of a specimen without a sieve table (one size or a mix)."""
    lo, hi = float(diameters_m.min()), float(diameters_m.max())
    d = np.geomspace(lo * 0.8, hi * 1.25, 300)
    pm, pn = passing_curve(diameters_m, d)
    fig, ax = plt.subplots(figsize=(6, 4))
    ax.plot(d * 1e3, pm, "C3-", label="specimen, by mass")
    ax.plot(d * 1e3, pn, "C0--", label="specimen, by number")
    ax.set_xscale("log")
    ax.set_xlabel("diameter (mm)")
    ax.set_ylabel("percent passing")
    ax.set_ylim(-2, 102)
    ax.grid(True, which="both", alpha=0.3)
    ax.legend(fontsize=8)
    ax.set_title("grading of the specimen (no sieve table to compare with)")
    return _save(fig, Path(out))


@serialised
def study_plot(out, key: str, metric: str, summary: list[dict], paper: dict | None = None, log_x: bool = False,
               labels: list[str] | None = None) -> Path:
    """One study's metric against the swept value: ours as mean +- std over seeds, the paper's printed values."""
    fig, ax = plt.subplots(figsize=(5.5, 3.8))
    numeric = all(isinstance(r["value"], (int, float)) for r in summary)
    xs = [r["value"] for r in summary] if numeric else list(range(len(summary)))
    ys = [r[metric + "_mean"] for r in summary]
    es = [r[metric + "_std"] or 0.0 for r in summary]
    ok = [y is not None for y in ys]
    ax.errorbar([x for x, k in zip(xs, ok) if k], [y for y, k in zip(ys, ok) if k],
                yerr=[e for e, k in zip(es, ok) if k], fmt="o-", color="C3", capsize=3, label="sievepack (mean +- std)")
    if paper:
        px = [float(k) for k in paper] if numeric else [i for i, r in enumerate(summary) if str(r["value"]) in paper]
        py = list(paper.values()) if numeric else [paper[str(r["value"])] for r in summary if str(r["value"]) in paper]
        ax.plot(px, py, "ks", mfc="none", ms=8, label="paper (printed values)")
    if not numeric:
        ax.set_xticks(xs)
        ax.set_xticklabels(labels or [str(r["value"]) for r in summary], fontsize=8)
    if log_x:
        ax.set_xscale("log")
    ax.set_xlabel(key)
    ax.set_ylabel(metric)
    ax.grid(True, alpha=0.3)
    ax.legend(fontsize=8)
    return _save(fig, Path(out))


@serialised
def across_n_plot(out, data: dict[str, dict[float, list[tuple[int, float, float]]]]) -> Path:
    """One panel per metric: each size ratio's mean +- std over seeds against N (log axis).

    ``data``: metric -> size ratio -> [(N, mean, std)], the points that have a value."""
    metrics = list(data)
    cols = 2 if len(metrics) > 1 else 1
    rows = -(-len(metrics) // cols)
    fig, axes = plt.subplots(rows, cols, figsize=(5.2 * cols, 3.6 * rows), squeeze=False)
    for ax, metric in zip(axes.flat, metrics):
        for k, (ratio, pts) in enumerate(sorted(data[metric].items(), reverse=True)):
            if not pts:
                continue
            n, m, e = zip(*sorted(pts))
            ax.errorbar(n, m, yerr=e, fmt="o-", color=f"C{k}", capsize=3, label=f"size ratio {ratio:g}")
        ax.set_xscale("log")
        ns = sorted({n for pts in data[metric].values() for n, _, _ in pts})
        ax.set_xticks(ns, [str(n) for n in ns], fontsize=8)  # the N of the study files, not log decades
        ax.xaxis.set_minor_formatter(matplotlib.ticker.NullFormatter())
        ax.set_xlabel("N (spheres)")
        ax.set_ylabel(metric, fontsize=8)
        ax.grid(True, alpha=0.3)
        ax.legend(fontsize=7)
    for ax in list(axes.flat)[len(metrics):]:
        ax.set_visible(False)
    return _save(fig, Path(out))


@serialised
def rdf_overlay_plot(out, curves: dict[str, tuple[np.ndarray, np.ndarray]]) -> Path:
    """g(r) of several specimens on one axis, with the d, sqrt(3) d and 2 d marks."""
    fig, ax = plt.subplots(figsize=(6, 4))
    for k, (label, (x, g)) in enumerate(curves.items()):
        ax.plot(x, g, lw=0.9, color=f"C{k}", label=label)
    for mark in (1.0, np.sqrt(3), 2.0):
        ax.axvline(mark, color="0.4", ls=":", lw=0.8)
    ax.axhline(1.0, color="0.6", lw=0.6)
    ax.set_xlim(0.5, 3.0)
    ax.set_xlabel("r / mean diameter")
    ax.set_ylabel("g(r)")
    ax.legend(fontsize=8)
    ax.set_title("radial distribution (dotted: d, sqrt(3) d, 2 d)")
    return _save(fig, Path(out))


@serialised
def grading_overlay_plot(out, soils: dict[str, tuple[SieveTable, list[tuple[np.ndarray, np.ndarray]]]]) -> Path:
    """Percent passing by mass, target (sieves) against every seed's specimen curve (sizes m, percent), one
    panel per soil."""
    fig, axes = plt.subplots(1, len(soils), figsize=(4.2 * len(soils), 3.8), squeeze=False, sharey=True)
    for ax, (label, (table, specimens)) in zip(axes[0], soils.items()):
        ax.plot(table.sizes_m * 1e3, table.passing_mass, "ks-", lw=1.0, label="target (sieves)")
        for k, (d, pm) in enumerate(specimens):
            ax.plot(np.asarray(d) * 1e3, pm, color="C3", alpha=0.7, lw=0.9, label="specimens (one per seed)" if k == 0 else None)
        ax.set_xscale("log")
        ax.xaxis.set_minor_formatter(matplotlib.ticker.NullFormatter())  # narrow ranges crowd minor labels
        ax.set_xlabel("diameter at the table's scale (mm)")
        ax.set_title(label)
        ax.grid(True, which="both", alpha=0.3)
        ax.legend(fontsize=7, loc="upper left")
    axes[0][0].set_ylabel("percent passing by mass")
    return _save(fig, Path(out))

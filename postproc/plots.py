"""Matplotlib figures, drawn without a display (Agg). Each function writes one PNG and returns its path."""
from __future__ import annotations

from pathlib import Path

import matplotlib

matplotlib.use("Agg")
import matplotlib.pyplot as plt  # noqa: E402
import numpy as np  # noqa: E402

from gsd.convert import RULES, convert  # noqa: E402
from gsd.curve import TargetCurve  # noqa: E402
from gsd.grading import passing_curve  # noqa: E402
from gsd.table import SieveTable  # noqa: E402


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
    fig.tight_layout()
    out = Path(out)
    out.parent.mkdir(parents=True, exist_ok=True)
    fig.savefig(out, dpi=120)
    plt.close(fig)
    return out

"""What one run cannot tell of its own error: the seed scatter measured on a like specimen.

A run's core-porosity interval comes from the spread of a few slabs or blocks of its own core box, and
against replicate seeds it was good only to a factor of 2.5-3 on graded and walled specimens and of about
70 on a mono periodic cell (docs/interval.md, One run's claim). The interval study measures the scatter
that one run cannot: the seed standard deviation of each of its specimens. This module picks the
studied specimen most like a run (the same sides and the same kind of grading, then the nearest core
box in depth and width, in d_max) and gives the 95 % prediction interval of one run from its seeds, the figure to take
where a factor of 2 in the interval matters. The table itself (postproc/like-specimens.json) is written
by `python -m sievepack.studies.interval --report`.
"""
from __future__ import annotations

import math

import numpy as np

# radii within 5 % of each other: one size (mono), else a grading
MONO_SPAN = 1.05


def specimen_kind(periodic: bool, radii) -> dict:
    """The two things a like specimen must share with a run: its sides and whether it has one size."""
    r = np.asarray(radii, float)
    return {"sides": "periodic" if periodic else "walled",
            "grading": "mono" if r.max() <= MONO_SPAN * r.min() else "graded"}


def like_specimen(kind: dict, core_depth_dmax: float, rows: list[dict], core_width_dmax: float | None = None) -> dict | None:
    """The studied specimen of the same sides and grading whose core box is nearest in depth and in its narrower
    side (in d_max, on log scales, summed); None when the study has none of this kind with a seed scatter."""
    same = [row for row in rows if row["sides"] == kind["sides"] and row["grading"] == kind["grading"]
            and row.get("seed_std") is not None and row.get("seeds", 0) >= 2]
    if not same:
        return None

    def distance(row):
        d = abs(math.log(row["core_depth_dmax"] / core_depth_dmax))
        if core_width_dmax and row.get("core_width_dmax"):
            d += abs(math.log(row["core_width_dmax"] / core_width_dmax))
        return d
    return min(same, key=distance)


def prediction_half_width(seed_std: float, seeds: int) -> float:
    """95 % half-width of one new run about the mean of ``seeds`` runs of standard deviation ``seed_std``:
    t(0.975, n - 1) s sqrt(1 + 1/n)."""
    from scipy.special import stdtrit  # Student's t quantile; scipy.stats would add 0.45 s to every analysis

    return float(stdtrit(seeds - 1, 0.975) * seed_std * math.sqrt(1.0 + 1.0 / seeds))


def seed_scatter(row: dict) -> dict:
    """What a run reports from its like specimen: which one, its seeds and standard deviation, the prediction
    half-width, and how far its own runs' intervals were from the seeds' (the worst factor, over or under)."""
    return {"specimen": row["title"], "seeds": row["seeds"], "seed_std": row["seed_std"],
            "half_width": prediction_half_width(row["seed_std"], row["seeds"]),
            "one_run_factor": row.get("one_run_factor"), "core_depth_dmax": row["core_depth_dmax"],
            "core_width_dmax": row.get("core_width_dmax"),
            "source": "docs/interval.md"}

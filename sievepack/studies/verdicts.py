"""Verdicts on the paper's figures: a printed value against ours, a stated trend against our slope.

Pure functions over a study's rows (one per point and seed); docs/paper/report.md prints what they return.

- A printed value is **within the seed spread** when it lies within two seed standard deviations
  of our mean: where one more seed of ours could fall. Our mean also carries its 95 % interval
  (t(0.975, n - 1) s / sqrt(n)), which says how well the mean itself is known.
- A stated trend is a direction ("rises" or "falls") of a quantity against the swept value. Our
  slope is the least-squares line through every stable seed's point (x on a log10 axis where the
  study plots one), with its 95 % interval from the fit's standard error (t with n - 2 degrees of
  freedom). **Reproduced** when the interval lies wholly on the paper's side of zero, **opposite**
  when wholly on the other, and **not resolved** when it straddles zero (flat within the scatter).
- A stated slowing ("the change drops above N = 10000") is judged on seeds at three values in order:
  the second step of the mean against the first, and a slope against another slope (a sweep run at
  two N), each difference with its 95 % interval, and the same three verdicts on it.
"""
from __future__ import annotations

import math

import numpy as np

DIRECTIONS = ("rises", "falls")
SPREAD_WIDTH = 2.0  # seed standard deviations


def t975(df: int) -> float:
    from scipy.stats import t as student_t  # deferred: scipy.stats is slow to import

    return float(student_t.ppf(0.975, df))


def printed_value(values: list[float], paper: float) -> dict:
    """Our seeds of one quantity at one point against the value the paper printed there."""
    xs = [float(v) for v in values if v is not None]
    if not xs:
        return {"n": 0, "mean": None, "std": None, "interval_95": None, "difference": None, "within_spread": None}
    mean = float(np.mean(xs))
    std = float(np.std(xs, ddof=1)) if len(xs) > 1 else None
    half = t975(len(xs) - 1) * std / math.sqrt(len(xs)) if std is not None else None
    within = None if std is None else abs(mean - paper) <= SPREAD_WIDTH * std
    return {"n": len(xs), "mean": mean, "std": std, "interval_95": half, "difference": mean - paper,
            "within_spread": within}


def trend(x: list[float], y: list[float], direction: str, log_x: bool = False) -> dict:
    """Our slope of y against x (per decade of x when ``log_x``) with its 95 % interval, and the verdict."""
    if direction not in DIRECTIONS:
        raise ValueError(f"direction must be one of {DIRECTIONS}, got {direction!r}")
    pts = [(float(a), float(b)) for a, b in zip(x, y) if a is not None and b is not None]
    xs = np.array([math.log10(a) if log_x else a for a, _ in pts])
    ys = np.array([b for _, b in pts])
    if len(pts) < 3 or len(set(xs.tolist())) < 2:
        return {"n": len(pts), "slope": None, "interval_95": None, "verdict": "not measured",
                "why": "no stable point yet" if not pts else "needs stable points at two or more values (three in all)"}
    a = np.vstack([xs, np.ones_like(xs)]).T
    (slope, icpt), res, *_ = np.linalg.lstsq(a, ys, rcond=None)
    dof = len(xs) - 2
    resid = ys - (slope * xs + icpt)
    s2 = float(resid @ resid) / dof if dof > 0 else 0.0
    se = math.sqrt(s2 / float(((xs - xs.mean()) ** 2).sum()))
    half = t975(dof) * se if dof > 0 else float("inf")
    sign = 1 if direction == "rises" else -1
    lo, hi = slope - half, slope + half
    if sign * lo > 0 and sign * hi > 0:
        verdict = "reproduced"
    elif sign * lo < 0 and sign * hi < 0:
        verdict = "opposite"
    else:
        verdict = "not resolved"
    return {"n": len(pts), "slope": float(slope), "interval_95": float(half), "standard_error": se, "dof": dof,
            "verdict": verdict, "why": None}


def _on_interval(d: float, half: float) -> str:
    """Reproduced when the interval of d lies wholly above zero, opposite when wholly below."""
    return "reproduced" if d - half > 0 else "opposite" if d + half < 0 else "not resolved"


def slows(first: list[float], middle: list[float], last: list[float]) -> dict:
    """Whether a quantity's change slows over three values of the swept variable, from the seeds at each.

    The steps are mean(middle) - mean(first) and mean(last) - mean(middle); the slowing is
    |step 1| - |step 2|, positive when the second step is the smaller. With both steps of one sign it
    is sign(step 1) (step 1 - step 2), whose 95 % interval, pooling the three seed variances, is
    t(0.975, n - 3) s_p sqrt(1/n1 + 4/n2 + 1/n3); with the second step turned back it is
    sign(step 1) (step 1 + step 2) = the ends' difference, s_p sqrt(1/n1 + 1/n3)."""
    groups = [[float(v) for v in g if v is not None] for g in (first, middle, last)]
    if any(len(g) < 1 for g in groups) or sum(len(g) for g in groups) < 4:
        return {"steps": None, "slowing": None, "interval_95": None, "verdict": "not measured",
                "why": "needs seeds at all three values (four in all)"}
    m = [float(np.mean(g)) for g in groups]
    steps = (m[1] - m[0], m[2] - m[1])
    dof = sum(len(g) for g in groups) - 3
    pooled = sum(float(((np.asarray(g) - mg) ** 2).sum()) for g, mg in zip(groups, m)) / dof
    turned = steps[0] * steps[1] < 0
    weights = 1 / len(groups[0]) + (0 if turned else 4 / len(groups[1])) + 1 / len(groups[2])
    half = t975(dof) * math.sqrt(pooled * weights)
    d = abs(steps[0]) - abs(steps[1])
    return {"steps": steps, "slowing": d, "interval_95": half, "verdict": _on_interval(d, half), "why": None}


def slope_shrinks(before: dict, after: dict) -> dict:
    """Whether a slope (a ``trend`` result) is smaller at ``after`` than at ``before``, in ``before``'s
    direction: d = sign(s_before) (s_before - s_after), its 95 % interval
    t(0.975, dof_b + dof_a) sqrt(se_b^2 + se_a^2)."""
    if before.get("slope") is None or after.get("slope") is None:
        return {"shrink": None, "interval_95": None, "verdict": "not measured",
                "why": "needs a measured slope at both"}
    d = math.copysign(1.0, before["slope"]) * (before["slope"] - after["slope"])
    half = t975(before["dof"] + after["dof"]) * math.hypot(before["standard_error"], after["standard_error"])
    return {"shrink": d, "interval_95": half, "verdict": _on_interval(d, half), "why": None}


def peak_position(values: list[float], expected: float, tolerance: float = 0.05) -> dict:
    """Where our RDF peak lies (r / mean diameter, per seed) against where the paper finds it."""
    xs = [float(v) for v in values if v is not None]
    if not xs:
        return {"n": 0, "mean": None, "std": None, "verdict": "not measured"}
    mean = float(np.mean(xs))
    return {"n": len(xs), "mean": mean, "std": float(np.std(xs, ddof=1)) if len(xs) > 1 else None,
            "verdict": "reproduced" if abs(mean - expected) <= tolerance else "not reproduced"}

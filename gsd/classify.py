"""Soil classification from the grading alone: USCS (ASTM D2487) and AASHTO (M 145).

Both systems also use plasticity (Atterberg limits) for the fines. A sieve curve has none,
so where a rule needs them the answer says so and names the candidates, rather than
assuming non-plastic fines.

USCS, coarse-grained part (less than 50 % passing the No. 200 sieve, 0.075 mm):
- gravel when more than half of the coarse fraction (retained on No. 200) is retained on
  the No. 4 sieve (4.75 mm), sand otherwise;
- fines under 5 %: well graded (GW: Cu >= 4, SW: Cu >= 6, and 1 <= Cc <= 3 for both) or
  poorly graded (GP, SP);
- fines 5-12 %: dual symbols, GW-GM or GW-GC and so on: the second part needs plasticity;
- fines over 12 %: GM or GC (SM or SC): plasticity decides;
- group names add "with sand" (gravel) or "with gravel" (sand) at 15 % or more of the other.
AASHTO, by P10, P40, P200 (percent passing 2.00, 0.425 and 0.075 mm), first group that fits:
A-1-a (P10 <= 50, P40 <= 30, P200 <= 15), A-1-b (P40 <= 50, P200 <= 25), both with PI <= 6;
A-3 (P40 over 50, the standard's "51 min" in whole percentages, P200 <= 10, non-plastic); A-2 (P200 <= 35, subgroup by LL and PI);
A-4 to A-7 (P200 >= 36, by LL and PI).
"""
from __future__ import annotations

from dataclasses import asdict, dataclass

import numpy as np

from gsd.grading import grading_metrics, passing_curve
from gsd.table import SieveTable

NO_200, NO_40, NO_10, NO_4 = 0.075e-3, 0.425e-3, 2.00e-3, 4.75e-3  # sieve openings, m


@dataclass(frozen=True)
class Grading:
    """What the rules read: percent passing by mass at the four sieves (None when the curve does not
    reach down to that size) and Cu, Cc (None when D10, D30 or D60 cannot be read)."""

    p200: float | None
    p40: float | None
    p10: float | None
    p4: float | None
    cu: float | None
    cc: float | None


def passing_at(sizes_m, passing, size: float) -> float | None:
    """Percent passing at ``size`` (m) read semi-log between the sieves; 100 above the coarsest sieve,
    0 below the finest when nothing passes it, None below the finest when something does."""
    s, p = np.asarray(sizes_m, float), np.asarray(passing, float)
    if size >= s[-1]:
        return 100.0
    if size <= s[0]:
        return 0.0 if p[0] == 0 else (float(p[0]) if size == s[0] else None)
    k = int(np.searchsorted(s, size))
    t = (np.log(size) - np.log(s[k - 1])) / (np.log(s[k]) - np.log(s[k - 1]))
    return float(p[k - 1] + t * (p[k] - p[k - 1]))


def table_grading(table: SieveTable) -> Grading:
    m = grading_metrics(table)
    at = {size: passing_at(table.sizes_m, table.passing_mass, size) for size in (NO_200, NO_40, NO_10, NO_4)}
    return Grading(at[NO_200], at[NO_40], at[NO_10], at[NO_4], m["Cu"], m["Cc"])


def specimen_grading(diameters_m, table: SieveTable | None = None) -> Grading:
    """The specimen's grading at its own scale (divide the diameters by gsd.scale first), D_x read
    at the table's sieves when there is a table, as the run report does."""
    d = np.asarray(diameters_m, float)
    pm, _ = passing_curve(d, np.array([NO_200, NO_40, NO_10, NO_4]))
    m = grading_metrics(d, table.sizes_m if table is not None else None)
    return Grading(*(float(v) for v in pm), m["Cu"], m["Cc"])


def uscs(g: Grading) -> dict:
    """USCS group symbol(s) and name from the grading; ``needs`` says what is missing for a single answer."""
    if g.p200 is None or g.p4 is None:
        return {"symbol": None, "name": None,
                "needs": "the curve does not reach the No. 200 sieve (0.075 mm) and passes something at its finest "
                         "sieve, so the fines content is unknown"}
    fines = g.p200
    if fines >= 50:
        return {"symbol": None, "name": "fine-grained soil (50 % or more passing No. 200)",
                "needs": "Atterberg limits (liquid limit, plasticity index): ML, CL, OL, MH, CH or OH"}
    gravel, sand = 100.0 - g.p4, g.p4 - fines
    major = "G" if gravel > (100.0 - fines) / 2 else "S"
    graded = _well_graded(major, g.cu, g.cc)
    other = sand if major == "G" else gravel
    base = "gravel" if major == "G" else "sand"
    with_other = (" with sand" if major == "G" else " with gravel") if other >= 15 else ""
    out = {"gravel_percent": gravel, "sand_percent": sand, "fines_percent": fines, "Cu": g.cu, "Cc": g.cc}
    if fines < 5:
        if graded is None:
            return {**out, "symbol": None, "name": None, "needs": "D10, D30 and D60 (Cu and Cc) for W or P"}
        symbol = major + ("W" if graded else "P")
        return {**out, "symbol": symbol, "name": f"{'well' if graded else 'poorly'}-graded {base}{with_other}",
                "needs": None}
    if fines <= 12:
        if graded is None:
            first = f"{major}W or {major}P"
            return {**out, "symbol": None, "name": None,
                    "needs": f"D10, D30 and D60 for {first}, and plasticity of the fines for -{major}M or -{major}C"}
        first = major + ("W" if graded else "P")
        return {**out, "symbol": f"{first}-{major}M or {first}-{major}C",
                "name": f"{'well' if graded else 'poorly'}-graded {base} with silt or with clay{with_other}",
                "needs": f"plasticity of the fines (Atterberg limits): -{major}M if silty, -{major}C if clayey"}
    return {**out, "symbol": f"{major}M or {major}C", "name": f"silty or clayey {base}{with_other}",
            "needs": f"plasticity of the fines (Atterberg limits): {major}M if silty, {major}C if clayey"}


def _well_graded(major: str, cu: float | None, cc: float | None) -> bool | None:
    if cu is None or cc is None:
        return None
    return cu >= (4.0 if major == "G" else 6.0) and 1.0 <= cc <= 3.0


def aashto(g: Grading) -> dict:
    """AASHTO M 145 group as far as the grading decides it; ``needs`` names the plasticity data that is missing."""
    if g.p200 is None or g.p40 is None or g.p10 is None:
        return {"group": None, "needs": "passing at 2.00, 0.425 and 0.075 mm; the curve does not reach them"}
    p10, p40, p200 = g.p10, g.p40, g.p200
    out = {"P10": p10, "P40": p40, "P200": p200}
    if p10 <= 50 and p40 <= 30 and p200 <= 15:
        return {**out, "group": "A-1-a", "needs": "PI <= 6 of the fraction passing No. 40 (else A-2-6 or A-2-7)"}
    if p40 <= 50 and p200 <= 25:
        return {**out, "group": "A-1-b", "needs": "PI <= 6 of the fraction passing No. 40 (else A-2-6 or A-2-7)"}
    if p40 > 50 and p200 <= 10:  # the standard's "51 min" in whole percentages
        return {**out, "group": "A-3", "needs": "non-plastic fines (else A-2-4 to A-2-7)"}
    if p200 <= 35:
        return {**out, "group": "A-2", "needs": "LL and PI for the subgroup A-2-4, A-2-5, A-2-6 or A-2-7"}
    return {**out, "group": "A-4 to A-7", "needs": "LL and PI (A-4, A-5, A-6 or A-7)"}


def classify(g: Grading) -> dict:
    """Both systems, and the grading they were read from, as one JSON-ready dict."""
    return {"uscs": uscs(g), "aashto": aashto(g), "grading": asdict(g)}

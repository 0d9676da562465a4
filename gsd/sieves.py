"""Standard sieve designations mapped to their nominal openings (ASTM E11, metres).

Designations are accepted as ``#200``, ``No. 200``, ``No.200``, ``200`` is *not* accepted
(a bare number is a size, not a sieve), and inch sieves as ``3/8in``, ``3/8"``, ``1 1/2in``, ``1.5in``.
"""
from __future__ import annotations

import re
from fractions import Fraction

# ASTM E11 nominal openings in millimetres, keyed by the "No." designation.
_NUMBER_SIEVES_MM = {
    "3.5": 5.60, "4": 4.75, "5": 4.00, "6": 3.35, "7": 2.80, "8": 2.36, "10": 2.00,
    "12": 1.70, "14": 1.40, "16": 1.18, "18": 1.00, "20": 0.850, "25": 0.710,
    "30": 0.600, "35": 0.500, "40": 0.425, "45": 0.355, "50": 0.300, "60": 0.250,
    "70": 0.212, "80": 0.180, "100": 0.150, "120": 0.125, "140": 0.106,
    "170": 0.090, "200": 0.075, "230": 0.063, "270": 0.053, "325": 0.045,
    "400": 0.038, "450": 0.032, "500": 0.025, "635": 0.020,
}

# ASTM E11 inch designations (alternative sieve names) and their nominal openings in mm.
_INCH_SIEVES_MM = {
    Fraction(5): 125.0, Fraction(106, 25): 106.0, Fraction(4): 100.0, Fraction(7, 2): 90.0,
    Fraction(3): 75.0, Fraction(5, 2): 63.0, Fraction(2): 50.0, Fraction(7, 4): 45.0,
    Fraction(3, 2): 37.5, Fraction(5, 4): 31.5, Fraction(1): 25.0, Fraction(7, 8): 22.4,
    Fraction(3, 4): 19.0, Fraction(5, 8): 16.0, Fraction(53, 100): 13.2, Fraction(1, 2): 12.5,
    Fraction(7, 16): 11.2, Fraction(3, 8): 9.5, Fraction(5, 16): 8.0, Fraction(53, 200): 6.7,
    Fraction(1, 4): 6.3,
}

_NUMBER_RE = re.compile(r"^(?:#|no\.?\s*)(\d+(?:\.\d+)?)$", re.IGNORECASE)
_INCH_RE = re.compile(r"^(\d+(?:\.\d+)?|\d+/\d+|\d+\s+\d+/\d+)\s*(?:in|inch|\")$", re.IGNORECASE)


def _parse_inch(text: str) -> Fraction:
    parts = text.split()
    return sum((Fraction(p) for p in parts), Fraction(0))


def sieve_opening_m(designation: str) -> float | None:
    """Nominal opening in metres of an ASTM E11 sieve designation, or None if it is not one."""
    text = designation.strip()
    m = _NUMBER_RE.match(text)
    if m:
        key = m.group(1).rstrip("0").rstrip(".") if "." in m.group(1) else m.group(1)
        mm = _NUMBER_SIEVES_MM.get(key)
        return None if mm is None else mm * 1e-3
    m = _INCH_RE.match(text)
    if m:
        mm = _INCH_SIEVES_MM.get(_parse_inch(m.group(1)))
        return None if mm is None else mm * 1e-3
    return None


def looks_like_designation(text: str) -> bool:
    """True for text shaped like a sieve name (``#4``, ``No. 10``, ``3/8in``), known or not."""
    t = text.strip()
    return bool(_NUMBER_RE.match(t) or _INCH_RE.match(t))

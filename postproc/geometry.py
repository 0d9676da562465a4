"""Exact volumes of spheres cut by planes and boxes (pure functions, metres)."""
from __future__ import annotations

import numpy as np

_GL = {k: np.polynomial.legendre.leggauss(k) for k in (24, 96)}


def sphere_volume(r):
    return 4.0 / 3.0 * np.pi * np.asarray(r, float) ** 3


def slab_volume(zc, r, z0, z1):
    """Volume of each sphere (centre height zc, radius r) between the planes z = z0 and z = z1 (exact)."""
    zc, r = np.asarray(zc, float), np.asarray(r, float)
    a = np.clip(z0 - zc, -r, r)
    b = np.clip(z1 - zc, -r, r)
    prim = lambda t: np.pi * (r ** 2 * t - t ** 3 / 3.0)  # noqa: E731
    return np.maximum(prim(b) - prim(a), 0.0)


def _chord_primitive(x, R):
    """Antiderivative of sqrt(R^2 - x^2), for |x| <= R."""
    x = np.clip(x, -R, R)
    return 0.5 * (x * np.sqrt(np.maximum(R * R - x * x, 0.0)) + R * R * np.arcsin(np.where(R > 0, x / np.where(R > 0, R, 1), 0)))


def _quadrant(u, v, R):
    """Area of the disk of radius R (centred at 0) with X >= u and Y >= v."""
    half = 2.0 * (_chord_primitive(R, R) - _chord_primitive(u, R))  # disk with X >= u
    vp = np.abs(v)
    w = np.sqrt(np.maximum(R * R - vp * vp, 0.0))
    lo = np.clip(u, -w, w)
    upper = np.where(vp < R, (_chord_primitive(w, R) - _chord_primitive(lo, R)) - vp * (w - lo), 0.0)
    upper = np.maximum(upper, 0.0)
    return np.where(v >= 0, upper, half - upper)


def disk_rect_area(cx, cy, R, x0, x1, y0, y1):
    """Area of each disk (centre cx, cy, radius R) inside the rectangle [x0, x1] x [y0, y1] (closed form)."""
    a0, a1 = x0 - cx, x1 - cx
    b0, b1 = y0 - cy, y1 - cy
    area = _quadrant(a0, b0, R) - _quadrant(a1, b0, R) - _quadrant(a0, b1, R) + _quadrant(a1, b1, R)
    return np.clip(area, 0.0, np.pi * R * R)


def sphere_box_volume(x, y, z, r, box, points: int = 96):
    """Volume of each sphere inside the box ((x0, x1), (y0, y1), (z0, z1)); each bound a number, or an
    array with one box per sphere.

    Spheres wholly inside or outside, or crossing one face (a cap), are exact; spheres crossing
    an edge or a corner integrate the exact
    disk-rectangle area over height (z = zc + r sin t) with 96-point Gauss-Legendre
    quadrature, to about 1e-7 of the sphere's volume (the disk area has a kink where the disk
    radius passes a rectangle edge); ``points`` = 24 is about four times faster, to 2e-4 of it.
    """
    x, y, z, r = (np.asarray(a, float) for a in (x, y, z, r))
    (x0, x1), (y0, y1), (z0, z1) = [tuple(np.broadcast_to(np.asarray(b, float), r.shape) for b in pair) for pair in box]
    vol = np.zeros_like(r)
    inside = (x - r >= x0) & (x + r <= x1) & (y - r >= y0) & (y + r <= y1) & (z - r >= z0) & (z + r <= z1)
    outside = (x + r <= x0) | (x - r >= x1) | (y + r <= y0) | (y - r >= y1) | (z + r <= z0) | (z - r >= z1)
    vol[inside] = sphere_volume(r[inside])
    cut = ~inside & ~outside
    # A sphere crossing exactly one face loses one cap: closed form, no quadrature.
    gaps = np.stack([x - x0, x1 - x, y - y0, y1 - y, z - z0, z1 - z])  # centre-to-face distances
    crossing = gaps < r
    one = cut & (crossing.sum(axis=0) == 1)
    if np.any(one):
        h = r[one] - gaps[:, one].min(axis=0)  # cap height beyond the face
        vol[one] = sphere_volume(r[one]) - np.pi * h ** 2 * (3 * r[one] - h) / 3.0
    cut &= ~one
    if np.any(cut):
        xc, yc, zc, rc = x[cut], y[cut], z[cut], r[cut]
        bx0, bx1, by0, by1 = (b[cut][:, None] for b in (x0, x1, y0, y1))
        # z = zc + R sin(t) removes the square-root ends of the disk radius R cos(t).
        t0 = np.arcsin(np.clip((z0[cut] - zc) / rc, -1.0, 1.0))
        t1 = np.arcsin(np.clip((z1[cut] - zc) / rc, -1.0, 1.0))
        half = 0.5 * (t1 - t0)
        mid = 0.5 * (t1 + t0)
        gx, gw = _GL[points]
        ts = mid[:, None] + half[:, None] * gx[None, :]
        rr = rc[:, None] * np.cos(ts)
        areas = disk_rect_area(xc[:, None], yc[:, None], rr, bx0, bx1, by0, by1)
        vol[cut] = np.maximum(half, 0) * ((areas * rr) @ gw)
    return vol

"""The paper's contact law and time scales, as pure functions (SI units throughout).

Linear law (Eq. 4-6), YADE style (Ip2_FrictMat_FrictMat_FrictPhys):
  kn_ij = 2 E r_i r_j / (r_i + r_j)            (both spheres of modulus E)
  kn_wall,i = E r_i                              (a wall counts as a sphere of the same radius)
  ks = kn * (nu_a + nu_b) / 2                    (YADE's "poisson" is the ks/kn ratio)
  mu = tan(min(phi_a, phi_b))                    (Coulomb cap, Eq. 6)
Damping: YADE's local (Cundall) damping alpha scales the force by (1 -/+ alpha) as a sphere
loads and unloads, which dissipates kinetic energy per contact so that the restitution
coefficient is e = sqrt((1 - alpha) / (1 + alpha)) (0.816 for alpha = 0.2). LIGGGHTS has no
local damping, so sievepack gives every contact a viscous dashpot with that restitution:
damping ratio xi = -ln e / sqrt(pi^2 + ln^2 e), gamma = 2 xi sqrt(k / m_eff) (LIGGGHTS
multiplies gamma by m_eff). Unlike local damping it does not slow a sphere in free fall.
"""
from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

G = 9.81  # m/s^2


def sphere_mass(radius, density):
    return density * 4.0 / 3.0 * math.pi * np.asarray(radius, float) ** 3


def restitution_from_local_damping(alpha: float) -> float:
    """Restitution coefficient of a linear contact damped by YADE's local damping ``alpha``."""
    return math.sqrt((1.0 - alpha) / (1.0 + alpha))


def damping_ratio(e: float) -> float:
    """Critical damping ratio of a linear spring-dashpot contact with restitution ``e``."""
    if e >= 1.0:
        return 0.0
    ln = math.log(e)
    return -ln / math.sqrt(math.pi ** 2 + ln ** 2)


@dataclass(frozen=True)
class ContactTables:
    """Per-atom-type-pair contact constants. Types 1..K are size classes, type K+1 the walls.

    Arrays are (K+1) x (K+1), index [i-1][j-1] for types i, j. Units: kn, kt in N/m,
    gamman, gammat in 1/s (LIGGGHTS multiplies them by m_eff), mu dimensionless.
    """

    kn: np.ndarray
    kt: np.ndarray
    gamman: np.ndarray
    gammat: np.ndarray
    mu: np.ndarray
    restitution: float


def contact_tables(radii, density: float, youngs: float, poisson: float, wall_poisson: float,
                   friction_deg: float, wall_friction_deg: float, damping: float) -> ContactTables:
    """The linear law's constants for K size classes (``radii``) and the wall type."""
    r = np.asarray(radii, float)
    k = len(r)
    m = sphere_mass(r, density)
    kn = np.zeros((k + 1, k + 1))
    meff = np.zeros((k + 1, k + 1))
    ratio = np.full((k + 1, k + 1), poisson)
    mu = np.full((k + 1, k + 1), math.tan(math.radians(friction_deg)))
    kn[:k, :k] = 2.0 * youngs * np.outer(r, r) / np.add.outer(r, r)
    meff[:k, :k] = np.outer(m, m) / np.add.outer(m, m)
    kn[:k, k] = kn[k, :k] = youngs * r
    meff[:k, k] = meff[k, :k] = m
    ratio[:k, k] = ratio[k, :k] = 0.5 * (poisson + wall_poisson)
    ratio[k, k] = wall_poisson
    mu[:k, k] = mu[k, :k] = math.tan(math.radians(min(friction_deg, wall_friction_deg)))
    mu[k, k] = math.tan(math.radians(wall_friction_deg))
    # The wall-wall entry is never used by LIGGGHTS but must be a valid number.
    kn[k, k] = kn[:k, k].max()
    meff[k, k] = meff[:k, k].max()
    kt = kn * ratio
    e = restitution_from_local_damping(damping)
    xi = damping_ratio(e)
    gamman = 2.0 * xi * np.sqrt(kn / meff)
    gammat = 2.0 * xi * np.sqrt(kt / meff)
    return ContactTables(kn, kt, gamman, gammat, mu, e)


def hooke_kn(r_eff, m_eff, y_eff, v_char):
    """Normal stiffness of LIGGGHTS' material-based ``model hooke`` (N/m).

    kn = 16/15 sqrt(R*) Y* (15 m* V^2 / (16 sqrt(R*) Y*))^(1/5), V the characteristic velocity.
    """
    r_eff, m_eff = np.asarray(r_eff, float), np.asarray(m_eff, float)
    s = np.sqrt(r_eff)
    return 16.0 / 15.0 * s * y_eff * (15.0 * m_eff * v_char ** 2 / (16.0 * s * y_eff)) ** 0.2


def effective_modulus(y1, nu1, y2, nu2):
    return 1.0 / ((1 - nu1 ** 2) / y1 + (1 - nu2 ** 2) / y2)


def impact_speed(drop_height: float) -> float:
    """Speed of a sphere after falling ``drop_height`` metres from rest, m/s."""
    return math.sqrt(2.0 * G * drop_height)


def time_scales(radii, density: float, youngs: float, poisson: float, kn: np.ndarray, v_impact: float) -> dict:
    """The three limits the time step is a fraction of (seconds), each at its worst size class.

    rayleigh: pi r sqrt(rho/G) / (0.1631 nu + 0.8766), G = E / (2 (1 + nu)), smallest r;
    hertz: 2.87 (m*^2 / (r* Y*^2 v))^(1/5) at the impact speed v = sqrt(2 g h), smallest pair;
    spring: pi sqrt(m_eff / kn), the duration of a linear contact, over all type pairs and walls.
    """
    r = np.asarray(radii, float)
    k = len(r)
    m = sphere_mass(r, density)
    shear = youngs / (2.0 * (1.0 + poisson))
    rayleigh = float(math.pi * r.min() * math.sqrt(density / shear) / (0.1631 * poisson + 0.8766))
    y_eff = effective_modulus(youngs, poisson, youngs, poisson)
    rs, ms = r.min() / 2.0, m.min() / 2.0
    hertz = float(2.87 * (ms ** 2 / (rs * y_eff ** 2 * max(v_impact, 1e-9))) ** 0.2)
    meff = np.zeros((k + 1, k + 1))
    meff[:k, :k] = np.outer(m, m) / np.add.outer(m, m)
    meff[:k, k] = meff[k, :k] = m
    used = np.ones_like(meff, bool)
    used[k, k] = False  # walls never touch each other
    spring = float(np.min(math.pi * np.sqrt(meff[used] / kn[used])))
    return {"rayleigh_s": rayleigh, "hertz_s": hertz, "spring_s": spring,
            "critical_s": min(rayleigh, hertz, spring)}

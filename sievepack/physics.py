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


@dataclass(frozen=True)
class RollingTables:
    """Rolling resistance per type pair (types as ContactTables), for LAMMPS' ``rolling sds``:
    k_roll (N/m), gamma_roll (N s/m, not scaled by a mass), mu_roll, and the rolling mode's effective
    mass I_eff / R_eff^2 (kg) its time scale and critical damping are taken from."""

    k_roll: np.ndarray
    gamma_roll: np.ndarray
    mu_roll: np.ndarray
    m_roll: np.ndarray


def rolling_tables(radii, density: float, kt: np.ndarray, mu_r: float, stiffness: float,
                   damping: float) -> RollingTables:
    """Rolling resistance of K size classes and the walls: k_roll = ``stiffness`` kt, gamma_roll =
    ``damping`` x 2 sqrt(k_roll m_roll), mu_roll = ``mu_r`` everywhere (pairs and walls).

    The rolling displacement is R_eff times the relative rotation, and the torque R_eff times the
    rolling force, so the mode's mass is I_eff / R_eff^2 with 1/I_eff = 1/I_i + 1/I_j (I = 2/5 m r^2;
    a wall does not turn: I_i) and R_eff = ri rj/(ri + rj) (r at a wall).
    """
    r = np.asarray(radii, float)
    k = len(r)
    inertia = 0.4 * sphere_mass(r, density) * r ** 2
    m_roll = np.zeros((k + 1, k + 1))
    r_eff = np.outer(r, r) / np.add.outer(r, r)
    i_eff = np.outer(inertia, inertia) / np.add.outer(inertia, inertia)
    m_roll[:k, :k] = i_eff / r_eff ** 2
    m_roll[:k, k] = m_roll[k, :k] = inertia / r ** 2
    m_roll[k, k] = m_roll[:k, k].max()  # walls never touch each other; any valid number
    k_roll = stiffness * kt
    return RollingTables(k_roll, damping * 2.0 * np.sqrt(k_roll * m_roll), np.full_like(kt, mu_r), m_roll)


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


def time_scales(radii, density: float, youngs: float, poisson: float, kn: np.ndarray, v_impact: float,
                rolling: RollingTables | None = None) -> dict:
    """The three limits the time step is a fraction of (seconds), each at its worst size class.

    rayleigh: pi r sqrt(rho/G) / (0.1631 nu + 0.8766), G = E / (2 (1 + nu)), smallest r;
    hertz: 2.87 (m*^2 / (r* Y*^2 v))^(1/5) at the impact speed v = sqrt(2 g h), smallest pair;
    spring: pi sqrt(m_eff / kn), the duration of a linear contact, over all type pairs and walls;
    rolling (with ``rolling``): pi sqrt(m_roll / k_roll), the rolling spring's, likewise.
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
    out = {"rayleigh_s": rayleigh, "hertz_s": hertz, "spring_s": spring, "critical_s": min(rayleigh, hertz, spring)}
    if rolling is not None:  # the rolling spring's own period, pi sqrt(m_roll / k_roll), at its shortest
        out["rolling_s"] = float(np.min(math.pi * np.sqrt(rolling.m_roll[used] / rolling.k_roll[used])))
        out["critical_s"] = min(out["critical_s"], out["rolling_s"])
    return out


@dataclass(frozen=True)
class ImpactEstimate:
    """The worst coarse-on-fine impact of a deposition, head-on, from the contact law alone.

    ``peak`` is the largest of three overlaps: the two of the sandwich below and that of a sphere
    landing straight on the floor (which governs mono-sized beds).

    A sphere of the largest class (radius ``r_coarse``, mass ``m_coarse``) arrives at
    ``speed`` (m/s) squarely on one of the smallest class (``r_fine``) resting on a support:
    the floor, or a sphere of the smallest class in the bed (whichever is softer). The fine
    sphere is light (mass ratio (r_f/r_c)^3), so it is a spring in series between the two:
    compliance c = 1/kn_cf + 1/kn_fs, peak force F = v sqrt(m_c / c) (all the kinetic energy
    stored in the two springs; damping and gravity over the contact neglected, both of which
    lower the peak by a few per cent). Overlaps are F/kn over r_f, times (1 + 0.4
    (m_f/m_c)^(1/3)) for the fine sphere's own inertia, which the series picture leaves out:
    fitted to the two-mass sandwich integrated directly, it keeps the estimate at or above
    that peak, by at most 5 % from size ratio 1 to 16 (tests/sievepack/test_physics.py). Under the linear law
    (kn proportional to E r, m to rho r^3) they scale as v sqrt(rho/E) (r_c/r_f)^1.5 and do
    not depend on the sizes themselves, so upscaling a grading (gsd.scale) leaves them alone.
    """

    speed: float
    r_coarse: float
    r_fine: float
    fine_on_support: float   # overlap of the fine sphere with what it rests on, over r_fine
    coarse_on_fine: float    # overlap of the coarse sphere with the fine one, over r_fine
    support: str             # "floor" or "bed"
    direct: float = 0.0      # a sphere landing straight on the floor, overlap over its radius (the largest class)

    @property
    def peak(self) -> float:
        return max(self.fine_on_support, self.coarse_on_fine, self.direct)


def head_on_impact(radii, density: float, kn: np.ndarray, speed: float) -> ImpactEstimate:
    """:class:`ImpactEstimate` for size classes ``radii`` (ascending), contact stiffness matrix ``kn``
    ((K+1) x (K+1), the last row the walls, N/m) and arrival ``speed`` (m/s)."""
    r = np.asarray(radii, float)
    k = len(r)
    fine, coarse = int(np.argmin(r)), int(np.argmax(r))
    m_c = float(sphere_mass(r[coarse], density))
    k_cf = float(kn[coarse][fine])
    # the softer support gives the larger overlaps of the two
    supports = {"floor": float(kn[fine][k]), "bed": float(kn[fine][fine])}
    support = min(supports, key=supports.get)
    k_fs = supports[support]
    inertia = 1.0 + 0.4 * (float(sphere_mass(r[fine], density)) / m_c) ** (1.0 / 3.0)
    force = inertia * speed * math.sqrt(m_c / (1.0 / k_cf + 1.0 / k_fs))
    # Straight onto the floor: v sqrt(m / kn_wall) over r, the same for every class under the linear law.
    m = sphere_mass(r, density)
    direct = float(np.max(speed * np.sqrt(m / np.asarray(kn, float)[:k, k]) / r))
    return ImpactEstimate(speed, float(r[coarse]), float(r[fine]), force / k_fs / r[fine],
                          force / k_cf / r[fine], support, direct)


def speed_for_overlap(estimate: ImpactEstimate, limit: float) -> float:
    """The arrival speed (m/s) at which the head-on peak overlap of ``estimate`` would equal ``limit``."""
    return estimate.speed * limit / estimate.peak

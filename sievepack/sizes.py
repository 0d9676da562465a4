"""The size classes a scene inserts: mono-sized, a mix of radii, or a discretised sieve table."""
from __future__ import annotations

from dataclasses import dataclass, field

import numpy as np

from gsd.discrete import Discretisation, discretise, smallest_k
from gsd.table import SieveTable, load_table, table_from_rows
from sievepack.scene import Scene, resolve_path

DEFAULT_RADIUS = 0.0153  # the paper's base-case mean radius, m (Table 3)


@dataclass(frozen=True)
class SizeClasses:
    """Radii (m, ascending; class j is atom type j + 1) and number fractions, plus their origin."""

    radii: np.ndarray
    number_fractions: np.ndarray
    source: str
    table: SieveTable | None = None
    fidelity: dict = field(default_factory=dict)
    discretisation: Discretisation | None = None  # the K classes of a sieve table, at the table's scale

    @property
    def k(self) -> int:
        return len(self.radii)

    @property
    def mass_fractions(self) -> np.ndarray:
        w = self.number_fractions * self.radii ** 3
        return w / w.sum()

    @property
    def mean_volume(self) -> float:
        """Number-weighted mean sphere volume, m^3."""
        return float(np.sum(self.number_fractions * 4.0 / 3.0 * np.pi * self.radii ** 3))


def size_classes(scene: Scene) -> SizeClasses:
    g = scene["gsd"]
    if g["table"] is not None or g["rows"] is not None:
        if g["table"] is not None:
            table = load_table(resolve_path(scene, g["table"]), units=g["units"], normalize=g["normalize"])
        else:
            table = table_from_rows(g["rows"], f"{scene.source}: gsd.rows", units=g["units"], normalize=g["normalize"])
        disc = discretise(table, g["classes"], g["rule"]) if g["classes"] else smallest_k(table, g["tolerance"], g["rule"])
        fidelity = disc.report() | {"size_scale": g["scale"]}
        return SizeClasses(disc.radii_m * g["scale"], disc.number_weights, table.source, table, fidelity, disc)
    if g["mix_radii"] is not None:
        order = np.argsort(g["mix_radii"])
        radii = np.asarray(g["mix_radii"])[order]
        frac = np.asarray(g["mix_number_fractions"])[order]
        keep = frac > 0
        return SizeClasses(radii[keep], frac[keep], "gsd.mix_radii")
    radius = g["radius"] if g["radius"] is not None else DEFAULT_RADIUS
    return SizeClasses(np.array([radius]), np.array([1.0]), "gsd.radius")

"""The LIGGGHTS distribution block (templates/liggghts/distribution.lmp.j2), shared by `gsd templates` and the deck."""
from __future__ import annotations

import numpy as np

from gsd.discrete import Discretisation
from sievepack.primes import prime_seeds
from sievepack.templating import render


def distribution_context(radii, number_fractions, source: str, seed: int, rule: str = "exact",
                         max_dev_sieves: float = 0.0, sup_dev: float = 0.0) -> dict:
    """Template values for K classes (radii in m, ascending; class j is atom type j + 1)."""
    radii = np.asarray(radii, float)
    number_fractions = np.asarray(number_fractions, float)
    mass = number_fractions * radii ** 3
    mass = mass / mass.sum()
    seeds = prime_seeds(seed, len(radii) + 1)
    classes = [{"type": j + 1, "radius": float(r), "number_fraction": float(w), "mass_fraction": float(m), "seed": s}
               for j, (r, w, m, s) in enumerate(zip(radii, number_fractions, mass, seeds[1:]))]
    return {"k": len(radii), "rule": rule, "source": source, "seed": seeds[0], "classes": classes,
            "max_dev_sieves": float(max_dev_sieves), "sup_dev": float(sup_dev)}


def liggghts_distribution(disc: Discretisation, source: str, density: float, seed: int) -> str:
    """The particletemplate/sphere lines and the particledistribution line, as they appear in the deck."""
    ctx = distribution_context(disc.radii_m, disc.number_weights, source, seed, disc.rule,
                               disc.deviation_at_sieves_pp.max(), disc.sup_deviation_pp)
    return render("liggghts/distribution.lmp.j2", dist=ctx, density=density)

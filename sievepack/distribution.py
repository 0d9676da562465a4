"""From a Discretisation to the LIGGGHTS distribution block (shared by `gsd templates` and the deck)."""
from __future__ import annotations

from gsd.discrete import Discretisation
from sievepack.primes import prime_seeds
from sievepack.templating import render


def distribution_context(disc: Discretisation, source: str, seed: int) -> dict:
    seeds = prime_seeds(seed, disc.k + 1)
    classes = [
        {"type": int(t), "radius": float(r), "number_fraction": float(w), "mass_fraction": float(m), "seed": s}
        for t, r, w, m, s in zip(disc.atom_types, disc.radii_m, disc.number_weights, disc.mass_weights, seeds[1:])
    ]
    return {"k": disc.k, "rule": disc.rule, "source": source, "seed": seeds[0], "classes": classes,
            "max_dev_sieves": float(disc.deviation_at_sieves_pp.max()), "sup_dev": disc.sup_deviation_pp}


def liggghts_distribution(disc: Discretisation, source: str, density: float, seed: int) -> str:
    """The particletemplate/sphere lines and the particledistribution line, as they appear in the deck."""
    return render("distribution.lmp.j2", dist=distribution_context(disc, source, seed), density=density)

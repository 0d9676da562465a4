"""The demo's one-line result."""
from sievepack.studies.demo import headline

BASE = {"n_particles": 23500, "coordination_mean": 4.52, "stability_ratio": 0.0092, "wall_s": 600.0}


def test_the_headline_gives_the_interval_or_why_there_is_none():
    line = headline({**BASE, "porosity_bulk": 0.3149, "porosity_bulk_uncertainty": 0.0041})
    assert "bulk porosity 0.315 +- 0.004 (95 %; core box" in line
    thin = ("the core box (0.37 x 0.37 x 0.065 m) is thinner than the largest grain (0.0899 m) on a side: every "
            "block is, and their spread cannot be scaled to the box")
    line = headline({**BASE, "porosity_bulk": 0.3149, "porosity_bulk_uncertainty": None,
                     "porosity_bulk_uncertainty_note": thin})
    assert "bulk porosity 0.315 (interval n/a: the core box (0.37 x 0.37 x 0.065 m) is thinner than the largest " \
           "grain (0.0899 m) on a side, docs/metrics.md, The interval; core box" in line
    assert "+-" not in line
    line = headline({**BASE, "porosity_bulk": None, "porosity_bulk_note": "no bulk value: bed too thin"})
    assert "bulk porosity n/a (no bulk value: bed too thin)" in line

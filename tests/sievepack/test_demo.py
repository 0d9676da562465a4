"""The demo's one-line result."""
from sievepack.studies.demo import headline, width_line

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


def test_the_headline_says_when_spheres_were_still_in_flight_and_what_a_sphere_file_lacks():
    line = headline({**BASE, "porosity_bulk": 0.3149, "porosity_bulk_uncertainty": 0.0041, "spheres_in_flight": 3})
    assert line.endswith("; 3 sphere(s) in flight above the bed at the stop, outside the core box (report: Warnings; "
                         "stop.all_in_contact = true waits for them)")
    assert "in flight" not in headline({**BASE, "porosity_bulk": 0.3149, "porosity_bulk_uncertainty": 0.0041,
                                        "spheres_in_flight": 0})
    positions = {"n_particles": 500, "coordination_mean": 5.1, "porosity_bulk": 0.36, "porosity_bulk_uncertainty": 0.01}
    line = headline(positions)
    assert "S_c n/a (positions only: no forces)" in line and "solver" not in line


def test_the_demo_says_how_its_narrow_cell_reads_against_a_wider_one():
    measured = {"trades": {"cell width": {"lammps": {"seeds": 6, "porosity_bulk": {"difference": 0.0078,
                                                                                   "interval_95": 0.0041}}}}}
    line = width_line(measured)
    assert line.startswith("this cell is 2.1 d_max wide: on 6 seeds each it reads the core +0.008 +- 0.004 (95 %)")
    assert width_line({"trades": {}}) is None
    # once a 6.2 d_max cell reads as the 4.1 one, the headline says how far it is from the bulk, not "at least"
    measured["trades"]["cell width 6.2"] = {"lammps": {"seeds": 6, "porosity_bulk": {"difference": 0.001,
                                                                                     "interval_95": 0.003}}}
    wide = width_line(measured)
    assert "and that one as a 6.2 d_max cell (+0.001 +- 0.003, 6 seeds)" in wide and "about 0.008 under" in wide
    assert "at least" not in wide

"""`sievepack analyze` on a sphere CSV from another code, and on a finished run directory."""
import json
import math

import numpy as np
import pytest

from sievepack.cli import main


def test_analyze_spheres_csv_of_a_simple_cubic_block(tmp_path, capsys):
    n, d = 10, 0.01
    g = (np.arange(n) + 0.5) * d
    x, y, z = (a.ravel() for a in np.meshgrid(g, g, g, indexing="ij"))
    csv = tmp_path / "sc.csv"
    csv.write_text("x,y,z,r\n" + "\n".join(f"{a:.17g},{b:.17g},{c:.17g},{d / 2:.17g}" for a, b, c in zip(x, y, z)) + "\n")
    out = tmp_path / "m.json"
    assert main(["analyze", "--spheres", str(csv), "--box", "0", str(n * d), "0", str(n * d), "0",
                 "--json", str(out), "--no-plots"]) == 0
    m = json.loads(out.read_text())
    assert m["n_particles"] == 1000
    assert m["porosity_by_surface"]["max"]["porosity"] == pytest.approx(1 - math.pi / 6)
    # The core box is not commensurate with the lattice at its top, so only close.
    assert m["porosity_core"] == pytest.approx(1 - math.pi / 6, abs=0.02)
    assert m["coordination_source"] == "geometry"
    # Refuses to overwrite its own output.
    assert main(["analyze", "--spheres", str(csv), "--box", "0", "0.1", "0", "0.1", "0", "--json", str(out)]) == 2
    assert "exists already" in capsys.readouterr().err


def test_sphere_outside_the_box_is_named(tmp_path, capsys):
    csv = tmp_path / "o.csv"
    csv.write_text("x,y,z,r\n0.5,0.5,0.5,0.1\n2.0,0.5,0.5,0.1\n")
    assert main(["analyze", "--spheres", str(csv), "--box", "0", "1", "0", "1", "0", "--no-plots"]) == 2
    assert "line 3: sphere centre outside the box" in capsys.readouterr().err


@pytest.mark.solver
def test_analyze_a_run_again_agrees_with_the_run(small_run, tmp_path):
    out, result = small_run
    copy = tmp_path / "copy.json"
    assert main(["analyze", str(out), "--json", str(copy), "--no-plots"]) == 0
    m = json.loads(copy.read_text())
    assert m["porosity_paper"] == pytest.approx(result["porosity_paper"])
    assert m["coordination_mean"] == pytest.approx(result["coordination_mean"])
    for plot in ("porosity_profile.png", "rdf.png", "fabric.png", "stability.png"):
        assert (out / "plots" / plot).stat().st_size > 1000

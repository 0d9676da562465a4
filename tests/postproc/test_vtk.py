"""The ParaView file of a specimen reads back, with an independent reader (meshio), as what it claims."""
import json

import meshio
import numpy as np
import pytest

from postproc.dumps import last_frame, read_contacts


@pytest.mark.solver
def test_run_writes_a_vtk_file_with_spheres_contacts_and_fields(small_run):
    out, result = small_run
    mesh = meshio.read(out / "paraview.vtk")
    atoms = last_frame(out / "atoms.dump")
    contacts = read_contacts(out / "contacts.dump", atoms)
    n = result["n_particles"]
    assert len(mesh.points) == n
    assert set(mesh.point_data) == {"radius", "type", "contacts", "velocity"}
    np.testing.assert_allclose(mesh.points, np.column_stack([atoms["x"], atoms["y"], atoms["z"]]))
    np.testing.assert_allclose(mesh.point_data["radius"].ravel(), atoms["radius"])
    np.testing.assert_array_equal(mesh.point_data["type"].ravel(), atoms["type"].astype(int))
    assert mesh.point_data["velocity"].shape == (n, 3)
    cells = {block.type: block.data for block in mesh.cells}
    assert len(cells["vertex"]) == n
    # Every sphere-sphere contact is one line (the small scene has walled sides: nothing periodic).
    assert len(cells["line"]) == result["n_contacts"] == len(contacts)
    assert np.all(np.bincount(cells["line"].ravel(), minlength=n) == mesh.point_data["contacts"].ravel())
    fn = mesh.cell_data["normal_force"][1].ravel()
    assert np.all(fn > 0)
    assert np.all(mesh.cell_data["normal_force"][0] == 0)
    np.testing.assert_allclose(np.sort(fn), np.sort(np.linalg.norm(
        np.column_stack([contacts["fnx"], contacts["fny"], contacts["fnz"]]), axis=1)))
    assert json.loads((out / "metrics.json").read_text())["vtk"].endswith("paraview.vtk")


@pytest.mark.solver
def test_analyze_writes_a_vtk_file_for_a_dump_specimen(small_run, tmp_path):
    from sievepack.cli import main

    out, result = small_run
    dest = tmp_path / "atoms.metrics.json"
    assert main(["analyze", "--spheres", str(out / "atoms.dump"), "--contacts", str(out / "contacts.dump"),
                 "--metrics", str(dest)]) == 0
    mesh = meshio.read(tmp_path / "atoms.vtk")
    assert len(mesh.points) == result["n_particles"]
    assert sum(len(b.data) for b in mesh.cells if b.type == "line") == result["n_contacts"]
    m = json.loads(dest.read_text())
    assert m["porosity_paper"] == pytest.approx(result["porosity_paper"])
    assert m["coordination_mean"] == pytest.approx(result["coordination_mean"])
    assert (tmp_path / "atoms.report.md").exists()

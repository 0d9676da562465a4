"""Exports read back to the same spheres: YADE text, CSV, LAMMPS data, and the core cut."""
import json

import numpy as np
import pytest

from postproc.dumps import read_spheres_csv
from postproc.errors import PostprocError
from postproc.export import export_run, read_lammps_atoms


@pytest.fixture
def run_dir(tmp_path):
    rng = np.random.default_rng(3)
    g = (np.arange(6) + 0.5) * 0.02
    x, y, z = np.meshgrid(g, g, g, indexing="ij")
    pos = np.column_stack([x.ravel(), y.ravel(), z.ravel()]) + rng.uniform(-1e-3, 1e-3, (216, 3))
    r = rng.choice([0.004, 0.008], 216)
    types = np.where(r > 0.005, 2, 1)
    rows = "\n".join(f"{i + 1} {t} {float(p[0])!r} {float(p[1])!r} {float(p[2])!r} {float(rr)!r}" for i, (t, p, rr) in enumerate(zip(types, pos, r)))
    d = tmp_path / "run"
    d.mkdir()
    (d / "atoms.dump").write_text("ITEM: TIMESTEP\n10\nITEM: NUMBER OF ATOMS\n216\nITEM: BOX BOUNDS ff ff ff\n"
                                  "0 0.12\n0 0.12\n0 0.3\nITEM: ATOMS id type x y z radius\n" + rows + "\n")
    (d / "plan.json").write_text(json.dumps({"name": "t", "box": {"width": 0.12, "depth": 0.12, "height": 0.3},
                                             "density": 2600.0, "k": 2}))
    core = [[0.03, 0.09], [0.03, 0.09], [0.03, 0.09]]
    (d / "metrics.json").write_text(json.dumps({"core_box_m": core}))
    return d, pos, r, types, core


def test_yade_text_reads_back_to_the_same_spheres(run_dir, tmp_path):
    d, pos, r, _, _ = run_dir
    out = export_run(d, "yade", tmp_path / "s.txt")
    back = np.loadtxt(tmp_path / "s.txt", comments="#")  # the columns yade.ymport.text reads: x y z r
    np.testing.assert_array_equal(back, np.column_stack([pos, r]))
    assert out["spheres"] == 216


def test_csv_reads_back_with_ids_and_classes(run_dir, tmp_path):
    d, pos, r, types, _ = run_dir
    export_run(d, "csv", tmp_path / "s.csv")
    frame = read_spheres_csv(tmp_path / "s.csv")  # sievepack's own reader: x_m, radius_m are its aliases
    np.testing.assert_array_equal(frame["x"], pos[:, 0])
    np.testing.assert_array_equal(frame["radius"], r)
    np.testing.assert_array_equal(frame["class"], types)
    np.testing.assert_array_equal(frame["id"], np.arange(1, 217))


def test_lammps_data_and_the_core_cut(run_dir, tmp_path):
    d, pos, r, types, core = run_dir
    done = export_run(d, "lammps", tmp_path / "core.data", core=True)
    text = (tmp_path / "core.data").read_text()
    assert "0.03 0.09 xlo xhi" in text and "not periodic" in text
    rows = read_lammps_atoms(text)
    inside = np.all((pos >= 0.03) & (pos <= 0.09), axis=1)
    assert done["spheres"] == inside.sum() == len(rows) > 0
    np.testing.assert_array_equal(rows[:, 4:7], pos[inside])
    np.testing.assert_array_equal(rows[:, 2], 2 * r[inside])
    np.testing.assert_array_equal(rows[:, 1], types[inside])
    assert np.all(rows[:, 3] == 2600.0)


def test_an_export_never_replaces_a_file_without_force(run_dir, tmp_path):
    d = run_dir[0]
    target = tmp_path / "s.txt"
    target.write_text("mine")
    with pytest.raises(PostprocError, match="exists already; pass --force"):
        export_run(d, "yade", target)
    assert target.read_text() == "mine"
    export_run(d, "yade", target, force=True)
    assert target.read_text().startswith("# t:")


@pytest.mark.solver
def test_lammps_reads_the_exported_data_file(run_dir, tmp_path):
    from postproc.lammps_lib import import_lammps

    d, pos, r, _, _ = run_dir
    export_run(d, "lammps", tmp_path / "s.data")
    lmp = import_lammps().lammps(cmdargs=["-log", "none", "-screen", "none", "-nocite"])
    try:
        lmp.commands_list(["units si", "atom_style sphere", "atom_modify map array", f"read_data {tmp_path / 's.data'}"])
        n = lmp.get_natoms()
        ids = np.array(lmp.numpy.extract_atom("id")[:n])  # a copy: the view dies with the instance
        x = np.array(lmp.numpy.extract_atom("x")[:n])
        rad = np.array(lmp.numpy.extract_atom("radius")[:n])
    finally:
        lmp.close()
    order = np.argsort(ids)
    assert n == 216
    np.testing.assert_allclose(x[order], pos, rtol=0, atol=1e-15)
    np.testing.assert_allclose(rad[order], r, rtol=1e-15)

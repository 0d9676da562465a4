"""Parsers on real LAMMPS and LIGGGHTS dumps written in this test run, on damaged copies of them, and on sphere CSVs."""
import gzip
import shutil

import numpy as np
import pytest

from postproc.dumps import DumpError, read_contacts, read_data, read_dump, read_spheres_csv


def write(tmp_path, name, text):
    p = tmp_path / name
    p.write_text(text)
    return p


@pytest.mark.solver
@pytest.mark.parametrize("run", ["small_run", "small_run_liggghts"])
def test_real_atom_and_contact_dumps(run, request):
    out, _ = request.getfixturevalue(run)
    atoms = read_dump(out / "atoms.dump")[-1]
    assert len(atoms) == 300 and atoms.has("id", "x", "y", "z", "radius", "fx")
    contacts = read_contacts(out / "contacts.dump", atoms)  # LAMMPS' pair dump takes positions from the atoms
    assert np.all(contacts["delta"] > 0)
    data = read_data(out / "specimen.data")
    assert len(data) == 300
    order = np.argsort(data["id"])
    assert np.allclose(data["x"][order], atoms["x"][np.argsort(atoms["id"])], atol=1e-6)


@pytest.mark.solver
def test_gzipped_dump(small_run, tmp_path):
    out, _ = small_run
    gz = tmp_path / "atoms.dump.gz"
    with open(out / "atoms.dump", "rb") as src, gzip.open(gz, "wb") as dst:
        shutil.copyfileobj(src, dst)
    assert np.array_equal(read_dump(gz)[-1].data, read_dump(out / "atoms.dump")[-1].data)


@pytest.mark.solver
def test_truncated_dump_names_file_and_line(small_run, tmp_path):
    out, _ = small_run
    lines = (out / "atoms.dump").read_text().splitlines()
    cut = write(tmp_path, "cut.dump", "\n".join(lines[:100]) + "\n")
    with pytest.raises(DumpError, match=r"cut\.dump: line \d+: file ends inside a frame .*truncated"):
        read_dump(cut)


@pytest.mark.solver
def test_corrupt_cell_names_the_line(small_run, tmp_path):
    out, _ = small_run
    lines = (out / "atoms.dump").read_text().splitlines()
    lines[20] = lines[20].replace(lines[20].split()[3], "abc", 1)
    bad = write(tmp_path, "bad.dump", "\n".join(lines) + "\n")
    with pytest.raises(DumpError, match=r"bad\.dump: line 21: a value is not a number"):
        read_dump(bad)


def test_any_column_order_and_several_frames(tmp_path):
    frame = ("ITEM: TIMESTEP\n{t}\nITEM: NUMBER OF ATOMS\n2\nITEM: BOX BOUNDS ff ff ff\n0 1\n0 1\n0 1\n"
             "ITEM: ATOMS radius z id y x\n0.1 0.5 1 0.2 0.3\n0.2 0.6 2 0.4 0.7\n")
    p = write(tmp_path, "two.dump", frame.format(t=0) + frame.format(t=10))
    frames = read_dump(p)
    assert [f.timestep for f in frames] == [0, 10]
    assert list(frames[1]["x"]) == [0.3, 0.7] and list(frames[1]["radius"]) == [0.1, 0.2]


def test_nan_is_an_error_not_a_value(tmp_path):
    p = write(tmp_path, "nan.dump", "ITEM: TIMESTEP\n0\nITEM: NUMBER OF ATOMS\n1\nITEM: BOX BOUNDS ff ff ff\n"
              "0 1\n0 1\n0 1\nITEM: ATOMS id x\n1 nan\n")
    with pytest.raises(DumpError, match=r"line 10: NaN"):
        read_dump(p)


def test_sphere_csv(tmp_path):
    p = write(tmp_path, "s.csv", "x,y,z,r\n0.1,0.1,0.05,0.05\n0.3,0.1,0.05,0.05\n")
    f = read_spheres_csv(p)
    assert len(f) == 2 and list(f["radius"]) == [0.05, 0.05]
    with pytest.raises(DumpError, match=r"line 1: header lacks radius"):
        read_spheres_csv(write(tmp_path, "h.csv", "x,y,z\n1,2,3\n"))
    with pytest.raises(DumpError, match=r"line 3: a cell is not a number"):
        read_spheres_csv(write(tmp_path, "c.csv", "x,y,z,r\n1,1,1,1\n1,x,1,1\n"))

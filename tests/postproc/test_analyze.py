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
                 "--metrics", str(out), "--no-plots"]) == 0
    m = json.loads(out.read_text())
    assert m["n_particles"] == 1000
    assert m["porosity_by_surface"]["max"]["porosity"] == pytest.approx(1 - math.pi / 6)
    # The core box is not commensurate with the lattice at its top, so only close.
    assert m["porosity_core"] == pytest.approx(1 - math.pi / 6, abs=0.02)
    assert m["coordination_source"] == "geometry"
    # a person reads the headline and the report's path; a script asks for --json
    said = capsys.readouterr().out.splitlines()
    assert said[0].startswith("specimen: 1000 spheres, bulk porosity ") and "S_c n/a (positions only" in said[0]
    assert said[-1] == f"report: {m['report']}" and "solver" not in said[0]
    assert main(["analyze", "--spheres", str(csv), "--box", "0", str(n * d), "0", str(n * d), "0",
                 "--metrics", str(tmp_path / "m2.json"), "--no-plots", "--json"]) == 0
    summary = json.loads(capsys.readouterr().out)
    assert summary["n_particles"] == 1000 and summary["porosity_core"] == m["porosity_core"]
    assert set(summary) <= {"n_particles", "porosity_bulk", "porosity_bulk_uncertainty", "porosity_paper",
                            "porosity_core", "coordination_mean", "stability_ratio", "report", "vtk"}
    # Refuses to overwrite its own output.
    assert main(["analyze", "--spheres", str(csv), "--box", "0", "0.1", "0", "0.1", "0", "--metrics", str(out)]) == 2
    assert "exists already" in capsys.readouterr().err


def _simple_cubic_bed(n=30, layers=10, d=0.01):
    """Centres of a simple cubic bed n x n spheres wide and ``layers`` deep, resting on z = 0."""
    g = (np.arange(n) + 0.5) * d
    return [a.ravel() for a in np.meshgrid(g, g, g[:layers], indexing="ij")]


def _analyze_spheres(tmp_path, x, y, z, r, width, depth) -> dict:
    """`sievepack analyze --spheres` of equal spheres in a walled box from the origin; its metrics."""
    csv, out = tmp_path / "bed.csv", tmp_path / "m.json"
    csv.write_text("x,y,z,r\n" + "\n".join(f"{a:.17g},{b:.17g},{c:.17g},{r:.17g}" for a, b, c in zip(x, y, z)) + "\n")
    assert main(["analyze", "--spheres", str(csv), "--box", "0", str(width), "0", str(depth), "0",
                 "--metrics", str(out), "--no-plots"]) == 0
    return json.loads(out.read_text())


def test_a_sphere_in_flight_lifts_eq15_and_the_landed_reading_leaves_it_out(tmp_path):
    # a simple cubic bed 10 layers deep, 30 x 30 spheres, and one sphere 0.3 m above it: its column (one of the
    # 9 x 9 of 3.3 d) tops 0.3 m higher and lifts h_ave by 3.7 mm, which Eq. 15 reads; the landed reading is the bed's
    n, d = 30, 0.01
    x, y, z = (np.append(a, b) for a, b in zip(_simple_cubic_bed(n, 10, d), (0.155, 0.155, 0.395)))
    m = _analyze_spheres(tmp_path, x, y, z, d / 2, n * d, n * d)
    assert m["spheres_in_flight"] == 1
    solid = (n * n * 10 + 1) * math.pi / 6 * d ** 3
    assert m["porosity_paper_landed"] == pytest.approx(1 - solid / (0.1 * (n * d) ** 2))
    assert m["porosity_paper"] == pytest.approx(1 - solid / ((0.1 + 0.3 / 81) * (n * d) ** 2))


def test_the_core_fabric_leaves_out_a_wall_layer(tmp_path):
    # a simple cubic bed whose row against the y = 0 wall stands 1 mm off the rest: its contacts lie in the
    # wall's plane (x and z only), so the bed's F_xx - F_yy is 300 / 25200, where the core box, 2 d_max
    # clear of the walls, holds as many x as y contacts and reads none
    n, d, gap = 30, 0.01, 0.001
    x, y, z = _simple_cubic_bed(n, 10, d)
    m = _analyze_spheres(tmp_path, x, np.where(y > d, y + gap, y), z, d / 2, n * d, n * d + gap)
    assert m["fabric"]["n_contacts"] == 8700 + 8400 + 8100
    assert m["fabric"]["anisotropy_horizontal"] == pytest.approx(300 / 25200)
    assert 0 < m["fabric_core"]["n_contacts"] < m["fabric"]["n_contacts"]
    assert m["fabric_core"]["anisotropy_horizontal"] == pytest.approx(0, abs=1e-12)


def test_a_periodic_dump_is_analysed_as_a_periodic_cell(tmp_path):
    # simple cubic whose cell sides cut through a column of spheres: only a cell that counts the images
    # of those spheres reads 1 - pi/6, and only one that knows its sides are periodic accepts them
    n, nz, d = 10, 12, 0.01
    g, gz = np.arange(n) * d, (np.arange(nz) + 0.5) * d
    x, y, z = (a.ravel() for a in np.meshgrid(g, g, gz, indexing="ij"))
    rows = "\n".join(f"{i + 1} 1 {a:.17g} {b:.17g} {c:.17g} {d / 2:.17g}" for i, (a, b, c) in enumerate(zip(x, y, z)))
    dump = tmp_path / "atoms.dump"
    dump.write_text(f"ITEM: TIMESTEP\n0\nITEM: NUMBER OF ATOMS\n{len(x)}\nITEM: BOX BOUNDS pp pp ff\n0 {n * d}\n"
                    f"0 {n * d}\n0 {2 * nz * d}\nITEM: ATOMS id type x y z radius\n{rows}\n")
    out = tmp_path / "m.json"
    assert main(["analyze", "--spheres", str(dump), "--metrics", str(out), "--no-plots"]) == 0
    m = json.loads(out.read_text())
    # 0.01: the core box ends part-way through a layer (the wrapped spheres alone read 0.55)
    assert m["porosity_bulk"] == pytest.approx(1 - math.pi / 6, abs=0.01)
    assert m["porosity_bulk_uncertainty"] is not None and m["porosity_bulk_blocks"] >= 4


def test_sphere_outside_the_box_is_named(tmp_path, capsys):
    csv = tmp_path / "o.csv"
    csv.write_text("x,y,z,r\n0.5,0.5,0.5,0.1\n2.0,0.5,0.5,0.1\n")
    assert main(["analyze", "--spheres", str(csv), "--box", "0", "1", "0", "1", "0", "--no-plots"]) == 2
    assert "line 3: sphere centre outside the box" in capsys.readouterr().err


@pytest.mark.solver
def test_analyze_a_run_again_agrees_with_the_run(small_run, tmp_path):
    out, result = small_run
    copy = tmp_path / "copy.json"
    assert main(["analyze", str(out), "--metrics", str(copy), "--no-plots"]) == 0
    m = json.loads(copy.read_text())
    assert m["porosity_paper"] == pytest.approx(result["porosity_paper"])
    assert m["coordination_mean"] == pytest.approx(result["coordination_mean"])
    # mono spheres: no table to miss, so no grading error, and metrics.json says why
    assert m["grading_max_deviation_pp"] is None and "no sieve table" in m["grading_max_deviation_pp_note"]
    for plot in ("porosity_profile.png", "rdf.png", "fabric.png", "stability.png"):
        assert (out / "plots" / plot).stat().st_size > 1000


def _dump(path, rows, columns="id type x y z radius"):
    head = ["ITEM: TIMESTEP", "0", "ITEM: NUMBER OF ATOMS", str(len(rows)), "ITEM: BOX BOUNDS ff ff ff",
            "0 0.1", "0 0.1", "0 0.1", f"ITEM: ATOMS {columns}"]
    path.write_text("\n".join(head + [" ".join(str(v) for v in r) for r in rows]) + "\n")
    return path


@pytest.mark.parametrize("rows, message", [
    ([(1, 1, 0.05, 0.05, 0.01, 0.01), (1, 1, 0.02, 0.02, 0.01, 0.01)], "atom id 1 is listed 2 times"),
    ([(1, 1, 0.05, 0.05, 0.01, 0.0)], "atom id 1: radius must be positive, got 0"),
    ([(1, 1, 0.05, 0.05, 0.01, -0.01)], "atom id 1: radius must be positive, got -0.01"),
])
def test_a_dump_that_is_not_a_specimen_is_named(tmp_path, capsys, rows, message):
    code = main(["analyze", "--spheres", str(_dump(tmp_path / "a.dump", rows)), "--no-plots"])
    err = capsys.readouterr().err
    assert code == 2 and message in err and "Traceback" not in err


def test_a_box_that_cuts_spheres_or_is_not_finite_is_refused(tmp_path, capsys):
    dump = _dump(tmp_path / "a.dump", [(1, 1, 0.05, 0.05, 0.01, 0.01), (2, 1, 0.005, 0.05, 0.01, 0.01)])
    assert main(["analyze", "--spheres", str(dump), "--box", "0", "0.1", "0", "0.1", "0", "--no-plots"]) == 2
    assert "cuts through this sphere (50 % of its radius lies outside)" in capsys.readouterr().err
    assert main(["analyze", "--spheres", str(dump), "--box", "0", "nan", "0", "0.1", "0", "--no-plots"]) == 2
    assert "every bound must be a finite number" in capsys.readouterr().err


def test_a_corrupt_gzip_dump_is_one_line(tmp_path, capsys):
    import gzip

    good = gzip.compress(b"ITEM: TIMESTEP\n0\n" * 200)
    (tmp_path / "a.dump.gz").write_bytes(good[:10] + b"\x00" * 20 + good[30:])
    code = main(["analyze", "--spheres", str(tmp_path / "a.dump.gz"), "--no-plots"])
    err = capsys.readouterr().err
    assert code == 2 and "cannot read" in err and "Traceback" not in err


@pytest.mark.parametrize("name, text, message", [
    ("plan.json", '{"box": {"width": 0.2', "not valid JSON"),
    ("plan.json", '{"box": {}}', "lacks periodic"),
    ("plan.json", "[1, 2]", "expected a JSON object"),
])
def test_a_damaged_run_directory_is_named(small_run, tmp_path, capsys, name, text, message):
    import shutil

    out, _ = small_run
    damaged = tmp_path / "damaged"
    shutil.copytree(out, damaged)
    (damaged / name).write_text(text)
    code = main(["analyze", str(damaged)])
    err = capsys.readouterr().err
    assert code == 2 and message in err and "Traceback" not in err


def test_analyze_never_overwrites_a_named_json(small_run, tmp_path, capsys):
    out, _ = small_run
    mine = tmp_path / "mine.txt"
    mine.write_text("keep")
    assert main(["analyze", str(out), "--metrics", str(mine)]) == 2
    assert "exists already" in capsys.readouterr().err and mine.read_text() == "keep"


def test_resources_follow_the_specimens_own_scale(tmp_path):
    # A block of spheres written in mm but read as m, with one sphere far above the rest: the RDF keeps
    # at most 1000 bins and the porosity profile at most 10^4 slices, so the analysis stays small.
    n, d = 6, 10.0
    g = (np.arange(n) + 0.5) * d
    x, y, z = (a.ravel() for a in np.meshgrid(g, g, g, indexing="ij"))
    rows = [f"{a},{b},{c},{d / 2}" for a, b, c in zip(x, y, z)] + [f"30,30,1e6,{d / 2}"]
    csv = tmp_path / "mm.csv"
    csv.write_text("x,y,z,r\n" + "\n".join(rows) + "\n")
    out = tmp_path / "m.json"
    assert main(["analyze", "--spheres", str(csv), "--box", "0", str(n * d), "0", str(n * d), "0",
                 "--metrics", str(out), "--no-plots"]) == 0
    m = json.loads(out.read_text())
    assert 3 * d / 1000 <= m["rdf"]["dr_m"] <= 3 * d / 60
    assert len(m["porosity_profile"]["z_m"]) <= 10_000


def test_voronoi_porosity_is_not_applicable_in_a_core_thinner_than_two_coarse_grains():
    from postproc.analyze import start_voronoi_section

    rng = np.random.default_rng(0)
    n = 50
    data = np.column_stack([rng.uniform(0, 1, n), rng.uniform(0, 1, n), rng.uniform(0.2, 0.8, n), np.full(n, 0.05)])
    metrics = {"core_box_m": [[0.2, 0.8], [0.2, 0.8], [0.45, 0.6]], "footprint_m": [[0, 1], [0, 1]], "floor_z_m": 0.0}
    out = start_voronoi_section(data[:, :3], data[:, 3], metrics, False)()
    assert "porosity_cells" not in out and "1.5 d_max thick, under 2" in out["note"]


def test_a_plan_from_before_the_typed_plan_reads_in_todays_names():
    from postproc.analyze import _upgrade_plan

    old = {"threshold": 0.01, "engine": "lammps", "k": 1}
    assert _upgrade_plan(old) == {"stability_threshold": 0.01, "engine": "lammps", "k": 1, "sc_pair_force": "pair_style"}
    assert _upgrade_plan({"engine": "liggghts"})["sc_pair_force"] == "contact_law"
    assert old == {"threshold": 0.01, "engine": "lammps", "k": 1}  # the caller's dict is left alone


def test_a_core_box_smaller_than_a_coarse_grain_gives_no_bulk_porosity():
    # a walled box 4.4 d_max wide leaves a core 0.4 d_max across: one grain and its pores, no bulk value
    from postproc.analyze import specimen_metrics
    from postproc.dumps import Frame

    rng = np.random.default_rng(1)
    n = 4000
    r = np.where(np.arange(n) < 40, 0.5, 0.1)
    data = np.column_stack([rng.uniform(0.5, 3.9, n), rng.uniform(0.5, 3.9, n), rng.uniform(0.5, 8.0, n), r])
    frame = Frame(0, np.array([[0, 4.4], [0, 4.4], [0, 9]]), ("ff", "ff", "ff"), ["x", "y", "z", "radius"], data)
    m, _ = specimen_metrics(frame, ((0, 4.4), (0, 4.4)), 0.0)
    assert m["porosity_bulk"] is None and m["porosity_core"] is None
    assert "d_max^3, under 1" in m["core_box_note"] and "no bulk value" in m["porosity_bulk_note"]
    # the core measures name the same reason, not a bed too thin
    assert "d_max^3, under 1" in m["order"]["core_note"] and "d_max^3, under 1" in m["voronoi"]["note"]
    wide, _ = specimen_metrics(Frame(0, np.array([[0, 8.8], [0, 8.8], [0, 9]]), ("ff", "ff", "ff"),
                                     ["x", "y", "z", "radius"],
                                     np.concatenate([data + [dx, dy, 0, 0] for dx in (0, 4.4) for dy in (0, 4.4)])),
                               ((0, 8.8), (0, 8.8)), 0.0)
    assert wide["porosity_bulk"] is not None  # 4.8 d_max across: a box the grading can fill


def test_two_spheres_at_one_centre_are_named(tmp_path, capsys):
    # found by the CLI fuzz test: their contact has no normal, so the fabric tensor had none either
    csv = tmp_path / "s.csv"
    csv.write_text("x,y,z,r\n0.5,0.5,0.5,0.01\n0.2,0.2,0.2,0.01\n0.5,0.5,0.5,0.02\n")
    assert main(["analyze", "--spheres", str(csv), "--box", "0", "1", "0", "1", "0", "--no-plots"]) == 2
    err = capsys.readouterr().err
    assert "row 1: another sphere has the same centre" in err and len(err.strip().splitlines()) == 1

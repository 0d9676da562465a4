"""The CLI driven with generated input: every outcome is exit 0 with its output, or exit 2 with one line.

Generated sieve tables, scenes, sphere files and boxes go through the entry points that read
them (gsd convert / templates / sample, render, analyze --spheres). Nothing here starts a
solver. Besides the exit status, each example checks that nothing outside the output it named
was created or changed.
"""
import contextlib
import io
import string
from pathlib import Path

from hypothesis import HealthCheck, event, given, settings
from hypothesis import strategies as st

from sievepack.cli import main

FUZZ = settings(max_examples=60, deadline=None, derandomize=True, database=None, suppress_health_check=[HealthCheck.function_scoped_fixture])

_numbers = st.one_of(st.floats(allow_nan=True, allow_infinity=True), st.integers(-10**6, 10**6),
                     st.sampled_from(["", "1e300", "-0", "5_0", "٣", "１", "nan", "0x10", "1,5", '"3"']))
_cells = st.one_of(_numbers.map(str), st.text(string.printable, max_size=12))


def _call(argv) -> tuple[int, str]:
    out, err = io.StringIO(), io.StringIO()
    with contextlib.redirect_stdout(out), contextlib.redirect_stderr(err):
        try:
            code = main([str(a) for a in argv])
        except SystemExit as exc:  # argparse's own refusals
            code = exc.code
    return code, err.getvalue()


def _snapshot(root: Path) -> dict:
    return {p: p.stat().st_mtime_ns for p in root.rglob("*")}


def _check(code, err, before, after, allowed=()):
    event(f"exit {code}")
    assert code in (0, 2), err
    assert "Traceback" not in err
    if code == 2:
        lines = [ln for ln in err.strip().splitlines() if not ln.startswith("sievepack: warning")]
        assert len(lines) == 1 or lines[0].startswith("usage:"), err
    changed = {p for p in after if before.get(p) != after[p]}
    assert changed <= set(allowed) | {p for p in changed if any(a in p.parents for a in allowed)}, changed


@st.composite
def sieve_csv(draw):
    header = draw(st.sampled_from(["sieve,size_mm,passing_mass", "size_mm,passing", "size_in,passing_mass",
                                   "size_m,passing_mass", "size_mm,size_mm,passing", "a,b"]))
    rows = draw(st.lists(st.lists(_cells, min_size=1, max_size=4), max_size=8))
    good = draw(st.booleans())
    if good:  # a plausible table, so that the success path is exercised too
        sizes = sorted(draw(st.lists(st.floats(0.01, 100), min_size=2, max_size=6, unique=True)))
        passing = sorted(draw(st.lists(st.floats(0, 100), min_size=len(sizes), max_size=len(sizes))))
        passing[-1] = 100.0
        header = "size_mm,passing_mass"
        rows = [[repr(s), repr(p)] for s, p in zip(sizes, passing)]
    return header + "\n" + "\n".join(",".join(r) for r in rows) + "\n"


@FUZZ
@given(text=sieve_csv(), command=st.sampled_from(["convert", "templates", "sample"]))
def test_gsd_commands_on_generated_tables(text, command, tmp_path_factory):
    root = tmp_path_factory.mktemp("gsd")
    table = root / "t.csv"
    table.write_text(text)
    # --tolerance 20, not 5: the same code path, but in some runs of the whole suite the draws reached
    # tables of 19 classes whose 5 pp needs 20 000 spheres, and counting them took 35-55 s of the suite
    args = {"convert": ["gsd", "convert", table],
            "templates": ["gsd", "templates", table, "--tolerance", "20"],
            "sample": ["gsd", "sample", table, "-n", "50", "--seed", "1", "-o", root / "r.csv"]}[command]
    before = _snapshot(root)
    code, err = _call(args)
    _check(code, err, before, _snapshot(root), allowed=[root / "r.csv"])


_KEYS = ["box.width", "box.depth", "box.height", "box.sides", "gsd.radius", "gsd.scale", "particles.count",
         "material.density", "material.youngs_modulus", "material.friction_deg", "material.damping",
         "insertion.batch_percent", "insertion.drop_height", "insertion.release", "insertion.gap",
         "insertion.impact_limit", "insertion.interval_steps", "time.dt_fraction", "stop.max_steps",
         "scene.name", "engine.name", "nosuch.key", "box.nosuch"]
_values = st.one_of(_numbers.map(repr), st.sampled_from(["walls", "periodic", "above_bed", "fixed", "lammps",
                                                         "true", '"evil\\n"', "[1, 2]", "{a = 1}", '"a b"']))


_SENSIBLE = {"box.width": st.floats(0.15, 0.5), "box.sides": st.sampled_from(["walls", "periodic"]),
             "gsd.radius": st.floats(0.004, 0.02), "particles.count": st.integers(1, 200),
             "material.youngs_modulus": st.floats(1e6, 1e9), "insertion.release": st.sampled_from(["fixed", "above_bed"]),
             "insertion.drop_height": st.floats(0.1, 2.0), "time.dt_fraction": st.floats(0.01, 0.2)}
_sensible_sets = st.sampled_from(sorted(_SENSIBLE)).flatmap(
    lambda k: _SENSIBLE[k].map(lambda v: (k, repr(v) if not isinstance(v, str) else v)))


@FUZZ
@given(sets=st.lists(st.one_of(_sensible_sets, _sensible_sets, st.tuples(st.sampled_from(_KEYS), _values)),
                     max_size=4))
def test_render_with_generated_overrides(sets, tmp_path_factory):
    root = tmp_path_factory.mktemp("render")
    scene = root / "s.toml"
    scene.write_text('[gsd]\nradius = 0.01\n[particles]\ncount = 60\n[box]\nwidth = 0.2\ndepth = 0.2\n'
                     '[insertion]\nbatch_percent = 50\ndrop_height = 0.2\n')
    out = root / "deck"
    args = ["render", scene, "-o", out]
    for key, value in sets:
        args += ["--set", f"{key}={value}"]
    before = _snapshot(root)
    code, err = _call(args)
    _check(code, err, before, _snapshot(root), allowed=[out])
    if code == 0:
        assert (out / "in.deposit").is_file() and (out / "plan.json").is_file()
    else:
        assert not out.exists()  # a refused scene leaves nothing behind


@st.composite
def sphere_csv(draw):
    n = draw(st.integers(0, 30))
    header = draw(st.sampled_from(["x,y,z,r", "x,y,z,r", "x,y,z,radius", "x,y,z", "x,y,z,r,r"]))
    rows = []
    for _ in range(n):
        if draw(st.integers(0, 9)):  # mostly spheres that fit the unit box
            r = draw(st.floats(0.001, 0.05))
            rows.append([repr(draw(st.floats(r, 1.0 - r))) for _ in range(3)] + [repr(r)])
        else:
            rows.append([draw(_cells) for _ in range(draw(st.integers(1, 5)))])
    return header + "\n" + "\n".join(",".join(r) for r in rows) + "\n"


_bounds = st.one_of(st.floats(-2, 3), st.sampled_from([float("nan"), float("inf"), -1e300, 1e300]))


@FUZZ
@given(text=sphere_csv(), box=st.one_of(st.just([0.0, 1.0, 0.0, 1.0, 0.0]), st.lists(_bounds, min_size=5, max_size=5)),
       tolerance=st.one_of(st.none(), st.floats(allow_nan=True)))
def test_analyze_generated_spheres_and_boxes(text, box, tolerance, tmp_path_factory):
    root = tmp_path_factory.mktemp("analyze")
    csv = root / "s.csv"
    csv.write_text(text)
    args = ["analyze", "--spheres", csv, "--box", *box, "--no-plots"]
    if tolerance is not None:
        args.append(f"--contact-tolerance={tolerance!r}")
    before = _snapshot(root)
    code, err = _call(args)
    outputs = [root / "s.metrics.json", root / "s.vtk", root / "s.report.md"]  # --no-plots: no figures, the rest
    _check(code, err, before, _snapshot(root), allowed=outputs)
    if code == 0:
        assert (root / "s.metrics.json").is_file() and (root / "s.report.md").is_file()

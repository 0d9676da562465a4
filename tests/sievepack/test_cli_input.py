"""Careless input at the command line: one line naming what is wrong, exit status 2, nothing left behind."""
import pytest

from conftest import SMALL_SCENE, TABLE2
from sievepack.cli import main


def run_cli(argv, capsys):
    code = main([str(a) for a in argv])
    err = capsys.readouterr().err
    return code, err


@pytest.mark.parametrize("args, message", [
    (["-n", "1000000000000", "--seed", "1"], "-n must be within 1..1e+07"),
    (["-n", "10", "--seed", "-1"], "--seed must be a whole number >= 0"),
])
def test_gsd_sample_bounds(args, message, capsys):
    code, err = run_cli(["gsd", "sample", TABLE2, *args], capsys)
    assert code == 2 and message in err and "Traceback" not in err and len(err.strip().splitlines()) == 1


@pytest.mark.parametrize("argv", [["render", "{d}", "-o", "{d}/out"], ["run", "{d}", "--out", "{d}/out"],
                                  ["study", "{d}"], ["study", "{d}", "--emit", "slurm"], ["gsd", "convert", "{d}"],
                                  ["analyze", "--spheres", "{d}", "--box", "0", "1", "0", "1", "0"]])
def test_a_directory_where_a_file_belongs_is_one_line(argv, tmp_path, capsys):
    code, err = run_cli([a.format(d=tmp_path) for a in argv], capsys)
    assert code == 2 and str(tmp_path) in err and "Traceback" not in err and len(err.strip().splitlines()) == 1
    assert not (tmp_path / "out").exists()


def test_gsd_plot_refuses_what_it_cannot_or_must_not_write(tmp_path, capsys):
    code, err = run_cli(["gsd", "plot", TABLE2, "-o", tmp_path / "x.txt"], capsys)
    assert code == 2 and "name a file ending in .png" in err
    code, err = run_cli(["gsd", "plot", TABLE2, "-o", tmp_path / "no" / "such" / "g.png"], capsys)
    assert code == 2 and "does not exist" in err
    existing = tmp_path / "g.png"
    existing.write_bytes(b"keep me")
    code, err = run_cli(["gsd", "plot", TABLE2, "-o", existing], capsys)
    assert code == 2 and "exists already" in err and existing.read_bytes() == b"keep me"


def test_render_onto_a_file_is_refused(tmp_path, capsys):
    target = tmp_path / "deck"
    target.write_text("mine")
    code, err = run_cli(["render", SMALL_SCENE, "-o", target], capsys)
    assert code == 2 and "is not a directory" in err and target.read_text() == "mine"


def test_render_where_nothing_can_be_written_is_one_line(capsys):
    # /proc refuses new entries even to root, unlike a read-only folder.
    code, err = run_cli(["render", SMALL_SCENE, "-o", "/proc/sievepack-test/d"], capsys)
    assert code == 2 and "cannot write the deck" in err and len(err.strip().splitlines()) == 1


def test_a_launcher_with_a_wrong_placeholder_leaves_no_run_directory(tmp_path, capsys):
    code, err = run_cli(["run", SMALL_SCENE, "--np", "2", "--launcher", "mpirun -np {n}", "--out", tmp_path / "r",
                     "--quiet"], capsys)
    assert code == 2 and "{np} is the only placeholder" in err and not (tmp_path / "r").exists()


def test_zero_ranks_leave_no_run_directory(tmp_path, capsys):
    code, err = run_cli(["run", SMALL_SCENE, "--np", "0", "--out", tmp_path / "r", "--quiet"], capsys)
    assert code == 2 and "--np must be at least 1" in err and not (tmp_path / "r").exists()


def test_two_replacements_in_one_second_keep_both_aside(tmp_path):
    from sievepack.runner import keep_aside

    for text in ("first", "second"):
        (tmp_path / "run").mkdir()
        (tmp_path / "run" / "x").write_text(text)
        keep_aside(tmp_path / "run")
    kept = sorted(p for p in tmp_path.iterdir() if p.name.startswith("run.replaced-"))
    assert len(kept) == 2 and {(p / "x").read_text() for p in kept} == {"first", "second"}


def test_render_force_never_replaces_a_runs_deck(tmp_path, capsys):
    run = tmp_path / "run"
    assert main(["render", str(SMALL_SCENE), "-o", str(run)]) == 0
    (run / "atoms.dump").write_text("the specimen")
    deck = (run / "in.deposit").read_text()
    code, err = run_cli(["render", SMALL_SCENE, "-o", run, "--force", "--set", "insertion.seed=2"], capsys)
    assert code == 2 and "holds a run's results (atoms.dump)" in err and (run / "in.deposit").read_text() == deck


@pytest.mark.parametrize("value", ["-1e-3", "0.5", "nan"])
def test_contact_tolerance_out_of_range_is_one_line(value, tmp_path, capsys):
    csv = tmp_path / "s.csv"
    csv.write_text("x,y,z,r\n0.5,0.5,0.01,0.01\n")
    code, err = run_cli(["analyze", "--spheres", csv, "--box", 0, 1, 0, 1, 0, f"--contact-tolerance={value}",
                         "--no-plots"], capsys)
    assert code == 2 and "--contact-tolerance" in err and len(err.strip().splitlines()) == 1
    assert not (tmp_path / "s.metrics.json").exists()


def test_a_box_the_spheres_do_not_fill_is_refused(tmp_path, capsys):
    csv = tmp_path / "mm.csv"
    csv.write_text("x,y,z,r\n500,500,10,10\n300,300,10,10\n")  # sizes in mm, box in mm: the spheres fill a fifth
    code, err = run_cli(["analyze", "--spheres", csv, "--box", 0, 1000, 0, 1000, 0, "--no-plots"], capsys)
    assert code == 2 and "span 220 m along x, under 0.5 of the box's 1000 m" in err
    assert not (tmp_path / "mm.metrics.json").exists()


@pytest.mark.parametrize("command", ["render", "run"])
def test_an_unknown_preset_names_the_choices_and_writes_nothing(tmp_path, capsys, command):
    out = tmp_path / "d"
    code, err = run_cli([command, SMALL_SCENE, "--preset", "turbo", "-o" if command == "render" else "--out", out], capsys)
    assert code == 2 and "--preset turbo: no such preset (one of: fast, paper)" in err
    assert len(err.strip().splitlines()) == 1 and not out.exists()


@pytest.mark.solver
def test_a_run_ends_with_its_headline_and_report_or_with_json_when_asked(tmp_path, capsys):
    import json

    assert main(["run", str(SMALL_SCENE), "--out", str(tmp_path / "a"), "--quiet", "--no-plots"]) == 0
    said = capsys.readouterr().out.strip().splitlines()
    assert said[-2].startswith("specimen: ") and " S_c " in said[-2] and said[-2].endswith(" s")
    assert said[-1] == f"report: {tmp_path / 'a' / 'report.md'}"
    assert main(["run", str(SMALL_SCENE), "--out", str(tmp_path / "b"), "--quiet", "--no-plots", "--json"]) == 0
    result = json.loads(capsys.readouterr().out)
    assert result["stable"] and result["run_dir"] == str(tmp_path / "b") and "porosity_bulk" in result

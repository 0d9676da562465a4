"""The `sievepack` console script. Each subcommand calls one Python function and prints its result.

User errors (bad tables, scenes, failed runs) print one line, ``sievepack: error: ...``,
and exit with status 2; Ctrl-C exits with 130 (128 + SIGINT), saying where a run stopped; nothing
else is caught, so a bug still shows its traceback.

Each subcommand imports its module when it runs, on purpose: the whole package (numpy, scipy,
jinja2, matplotlib, the post-processing) takes over a second to import, and `sievepack --help` or
`sievepack gsd ...` need a fraction of it.
"""
from __future__ import annotations

import argparse
import json
import sys
from pathlib import Path

from sievepack import __version__
from sievepack.errors import USER_ERRORS, Interrupted, SievepackError
from sievepack.scene import SCHEMA, preset_overrides

DEFAULT_RULE = SCHEMA["gsd"]["rule"][0]
NO_PLOTS = "no figures (plots/); metrics.json and report.md as always; `sievepack analyze RUN_DIR` draws them later"


def _add_table_args(p: argparse.ArgumentParser) -> None:
    p.add_argument("table", help="sieve table CSV (size column + percent passing by mass)")
    p.add_argument("--units", choices=["mm", "m", "in"], help="unit of a plain 'size' column")
    p.add_argument("--normalize", action="store_true",
                   help="rescale a curve whose coarsest sieve passes less than 100 %%")


def _table(args):
    from gsd.table import load_table

    t = load_table(args.table, units=args.units, normalize=args.normalize)
    for w in t.warnings:
        print(f"sievepack: note: {args.table}: {w}", file=sys.stderr)
    return t


def _cmd_gsd(args) -> int:
    from sievepack import gsd_commands as g

    table = _table(args)
    if args.gsd_cmd == "convert":
        result = g.gsd_convert(table, args.rule)
        print(json.dumps(result, indent=2) if args.json else g.format_convert(result))
    elif args.gsd_cmd == "sample":
        diam, worst = g.gsd_sample(table, args.n, args.seed, args.stratified, args.rule)
        if args.output:
            g.write_radii(args.output, diam)
            print(f"wrote {len(diam)} radii (m) to {args.output}")
        else:
            print("radius_m")
            print("\n".join(f"{r:.9e}" for r in diam / 2))
        if worst is not None:
            print(f"# stratified: worst interval mass-share deviation {worst:.3f} percentage points", file=sys.stderr)
        for line in g.sample_n_lines(table, args.n, args.rule, args.tolerance):
            print(line, file=sys.stderr)
    elif args.gsd_cmd == "templates":
        disc, lines = g.gsd_templates(table, args.classes, args.tolerance, args.rule, args.density, args.seed)
        print(lines, end="")
        rep = disc.report()
        print(f"# fidelity: {rep['classes']} classes; mass passing at the sieves within "
              f"{rep['max_deviation_at_sieves_pp']:.3g} pp of the target; staircase within "
              f"{rep['sup_deviation_pp']:.3g} pp of the target curve at every size")
        for line in g.templates_n_lines(disc, table, args.grading_tolerance):
            print(line)
    elif args.gsd_cmd == "plot":
        out = g.gsd_plot(table, args.output, args.radii)
        print(f"wrote {out}")
    elif args.gsd_cmd == "classify":
        result = g.gsd_classify(table)
        print(json.dumps(result, indent=2) if args.json else g.format_classification(result, str(args.table)))
    return 0


# what `analyze --json` prints, the keys it has always printed
SUMMARY_KEYS = ("n_particles", "porosity_bulk", "porosity_bulk_uncertainty", "porosity_paper", "porosity_core",
                "coordination_mean", "stability_ratio", "report", "vtk")


def _headline(result: dict, as_json: bool = False, keys: tuple[str, ...] | None = None) -> None:
    """What a finished run prints last: its headline, a line per consolidation level, where its report is;
    with ``as_json``, the machine-readable summary instead (``keys`` of it, or all)."""
    from postproc.report import consolidation_lines, headline

    if as_json:
        print(json.dumps({k: v for k, v in result.items() if keys is None or k in keys}, indent=2, default=str))
        return
    print(headline(result))
    for line in consolidation_lines(result):
        print(line)
    print(f"report: {result.get('report')}")


def _cmd_consolidate(args) -> int:
    from sievepack.restart import consolidate_run

    result = consolidate_run(args.run_dir, preset_overrides(args.preset) + args.set, args.out, np_ranks=args.np,
                             force=args.force, launcher=args.launcher, progress=not args.quiet,
                             plots=not args.no_plots)
    _headline(result, args.json)
    return 0


def _cmd_render(args) -> int:
    from sievepack.deck import render_scene

    out = render_scene(args.scene, preset_overrides(args.preset) + args.set, args.output, force=args.force)
    print(f"rendered {out / 'in.deposit'}")
    return 0


def _cmd_run(args) -> int:
    from sievepack.runner import run_scene

    if args.resume:
        from sievepack.restart import resume_run

        given = [flag for flag, on in (("a scene", args.scene), ("--set", args.set), ("--preset", args.preset),
                                       ("--out", args.out), ("--force", args.force), ("--emit", args.emit)) if on]
        if given:
            raise_error(f"--resume {args.resume}: continues that run as its plan.json has it; {given[0]} does not go "
                        f"with it")
        result = resume_run(args.resume, np_ranks=args.np, launcher=args.launcher, progress=not args.quiet,
                            plots=not args.no_plots)
        _headline(result, args.json)
        return 0 if result["stable"] else 3

    if args.emit:
        from sievepack.cluster import emit_run

        target = emit_run(args.scene, preset_overrides(args.preset) + args.set, out=args.out, np_ranks=args.np,
                          nodes=args.nodes, module=args.module, force=args.force)
        print(f"wrote {target}; submit with: cd {target.parent} && sbatch {target.name}; afterwards: "
              f"sievepack analyze {target.parent}")
        return 0
    if args.nodes is not None or args.module is not None:
        raise_error("--nodes and --module go with --emit slurm (a local run uses --np and --launcher)")

    from sievepack.scene import load_scene
    from sievepack.target import run_targeted, target_porosity

    overrides = preset_overrides(args.preset) + args.set
    run = run_targeted if target_porosity(load_scene(args.scene, overrides)) else run_scene
    result = run(args.scene, overrides, out=args.out, np_ranks=args.np, force=args.force,
                 launcher=args.launcher, progress=not args.quiet, plots=not args.no_plots)
    _headline(result, args.json)
    if "target" in result and not args.json:
        print(target_line(result["target"]))
    if not result["stable"]:
        print(f"sievepack: error: {result['run_dir']}: {result['problem']} (specimen and metrics.json kept)",
              file=sys.stderr)
        return 3
    if result.get("target") and not result["target"]["met"]:
        print(f"sievepack: error: {result['run_dir']}: {result['target']['problem']}", file=sys.stderr)
        return 3
    return 0


def target_line(t: dict) -> str:
    """A targeted run's last line: what was asked and what came, in the quantity asked (D_r in percent)."""
    unc = t.get("uncertainty")
    unit = " %" if t["quantity"] == "relative_density" else ""
    said = "" if t["quantity"] == "porosity" or t.get("achieved") is None else \
        f"{t['quantity']} {t['achieved']:.4g}{unit}, "
    return (f"target: {t['quantity']} {t['value']:g}{unit} asked (porosity {t['porosity']:.3f}); achieved {said}porosity "
            + ("n/a" if t.get("achieved_porosity") is None else f"{t['achieved_porosity']:.3f}")
            + (f" +- {unc:.3f}" if unc is not None else "") + f", {'met' if t['met'] else 'missed'}; deposition "
            f"friction {t.get('deposition_friction_deg') or 0:.1f} deg"
            + (f", rolling resistance mu_r {t['rolling_friction']:.3g}" if t.get("rolling_friction") else "")
            + f", arrival {t.get('arrival')}, attempt {t.get('attempt')}, "
            f"calibration {t.get('calibration_s') or 0:.0f} s"
            + ("" if t["met"] or not t.get("reachable_porosity_scene") else
               "; this scene reaches porosity {:.3f}-{:.3f} (the cells' reach moved by its offset)".format(
                   *t["reachable_porosity_scene"])))


def _cmd_analyze(args) -> int:
    from postproc.analyze import analyze_run, analyze_spheres
    from sievepack.trades import measured_trades

    if args.spheres:
        metrics = analyze_spheres(args.spheres, args.box, json_out=args.metrics, plots=not args.no_plots,
                                  contacts_path=args.contacts, tolerance=args.contact_tolerance)
    else:
        if not args.run_dir:
            raise_error("give a RUN_DIR, or --spheres FILE (a sphere CSV with --box, or a custom dump)")
        if args.contacts or args.box:
            raise_error("--box and --contacts go with --spheres; a run directory has its own")
        from sievepack import cluster

        run_dir = Path(args.run_dir)
        if (run_dir / cluster.MARKER).exists() and not (run_dir / "metrics.json").exists():
            # a deck a cluster ran: judged from its log as `sievepack run` judges, then measured
            metrics = cluster.conclude_cluster_run(run_dir)
            if metrics.get("failed"):
                print(f"sievepack: error: {metrics['failed']}", file=sys.stderr)
                return 3
        else:
            metrics = analyze_run(run_dir, json_out=args.metrics, plots=not args.no_plots, trades=measured_trades())
    _headline(metrics, args.json, SUMMARY_KEYS)
    return 0


def _cmd_export(args) -> int:
    from postproc.export import export_run

    done = export_run(args.run_dir, args.format, args.output, core=args.core, force=args.force)
    print(f"wrote {done['spheres']} spheres ({done['format']}{', core box' if done['core'] else ''}) to {done['path']}")
    return 0


def _cmd_study(args) -> int:
    from sievepack.studies import study as S

    if args.emit and args.collect:
        raise_error("--emit and --collect are two steps: emit, run the array on the cluster, then collect")
    if not args.emit and (args.nodes is not None or args.module is not None):
        raise_error("--nodes and --module go with --emit slurm")
    if args.emit:
        script = S.emit_slurm(args.study, scale=args.scale, np_ranks=args.np, nodes=args.nodes, module=args.module)
        print(f"wrote {script} and {script.parent / 'points.txt'}; submit with: cd {script.parent} && sbatch "
              f"{script.name}; afterwards: sievepack study {args.study} --scale {args.scale} --collect")
        return 0
    if args.collect:
        result = S.collect(args.study, scale=args.scale)
    else:
        result = S.run_study(args.study, scale=args.scale, jobs=args.jobs, progress=not args.quiet,
                             plots=not args.no_plots)
    print(f"wrote {result['dir']}/report.md and summary.csv")
    return 0 if all(r["stable"] for r in result["rows"]) else 3


def _cmd_limits(args) -> int:
    from sievepack.limits import measure

    source = args.scene_or_table
    given = preset_overrides(args.preset) + args.set  # at the step the specimens will be made at
    if source and source.lower().endswith(".csv"):  # a bare table: the base scene's material and protocol
        scene, sets = None, [f"gsd.table={Path(source).resolve()}"] + given
    else:
        scene, sets = source, given
    r = measure(scene, sets, match_lab=args.match_lab, progress=not args.quiet)
    lines = [f"{r['source']}: {r['note']}"]
    for name, key in (("dense", "e_min"), ("loose", "e_max"), ("dense-rolling", "e_min"), ("loose-rolling", "e_max")):
        if name not in r["runs"]:
            continue
        if name == "dense-rolling":
            lines.append(f"  with rolling resistance mu_r {r['with_rolling']['rolling_friction']:g} (material.rolling_friction):")
        run = r["runs"][name]
        unc = f" +- {run['void_ratio_uncertainty']:.3f} (95 %)" if run["void_ratio_uncertainty"] is not None else ""
        solid = run["solid_fraction_core"]
        lines.append(f"  {key} = {run['void_ratio']:.3f}{unc} (porosity {run['porosity']:.3f}): mu_dep "
                     f"{run['deposition_friction_deg']:g} deg, {run['arrival']}; {run['n']} spheres, "
                     f"{run['wall_s']:.0f} s of solver, this call {run['this_call_s']:.0f} s"
                     + (f"; {100 * solid:.1f} % of the core solid-like" if solid is not None else "")
                     + f" ({run['run_dir']})")
    lab = r.get("lab_match")
    if lab:
        lines.append(f"  matched to the laboratory (e_min {lab['lab']['e_min']:g}, e_max {lab['lab']['e_max']:g}): "
                     f"mu_r {lab['rolling_friction']:.3g} gives e_max {lab['method']['e_max']:.3f} and e_min "
                     f"{lab['method']['e_min']:.3f}; kept for targeted runs of this soil with these limits. "
                     f"{lab['note']}")
    print(json.dumps(r, indent=2, default=str) if args.json else "\n".join(lines))
    return 0


def _cmd_paper(args) -> int:
    from sievepack.studies.paper import build_paper

    print(f"wrote {build_paper(args.scale)}")
    return 0


def _cluster_options(p, emit_help: str) -> None:
    p.add_argument("--emit", choices=["slurm"], help=emit_help)
    p.add_argument("--nodes", type=int, help="with --emit slurm: nodes to spread the ranks over (#SBATCH --nodes)")
    p.add_argument("--module", metavar="LINE",
                   help="with --emit slurm: a shell line that provides the solver on the nodes, e.g. "
                        "'module load lammps/2024' (sievepack's own solvers are put on PATH regardless)")


def raise_error(msg: str):
    raise SievepackError(msg)


READY_HELP = ("scene TOML, or the name of a ready scene (table2-demo, table2-rve, small, ...: `sievepack.scene."
              "READY_SCENES`); default: the paper's base case")


def build_parser() -> argparse.ArgumentParser:
    p = argparse.ArgumentParser(prog="sievepack", description=__doc__.splitlines()[0])
    p.add_argument("--version", action="version", version=f"sievepack {__version__}")
    sub = p.add_subparsers(dest="cmd", required=True)

    g = sub.add_parser("gsd", help="sieve tables to particle-size distributions")
    gs = g.add_subparsers(dest="gsd_cmd", required=True)
    c = gs.add_parser("convert", help="percent passing by mass and by number at every sieve")
    _add_table_args(c)
    c.add_argument("--rule", default=DEFAULT_RULE,
                   help=f"paper | uniform-diameter | uniform-mass (default {DEFAULT_RULE}, the rule a run deposits "
                        f"by default; the paper's Table 2 is --rule paper)")
    c.add_argument("--json", action="store_true")
    s = gs.add_parser("sample", help="sample sphere radii per Eq. 11")
    _add_table_args(s)
    s.add_argument("-n", type=int, required=True, help="number of spheres")
    s.add_argument("--seed", type=int, required=True)
    s.add_argument("--stratified", action="store_true", help="integer counts per interval that hit its mass share")
    s.add_argument("--rule", default=DEFAULT_RULE)
    s.add_argument("--tolerance", type=float, action="append",
                   help="also print the smallest N whose mass passing at the sieves is within T pp (repeatable; "
                        "default 5, 2, 1 and 0.5)")
    s.add_argument("-o", "--output", help="radii CSV to write (never overwritten)")
    t = gs.add_parser("templates", help="LIGGGHTS particletemplate/particledistribution lines")
    _add_table_args(t)
    t.add_argument("--classes", type=int, help="number of size classes K")
    t.add_argument("--tolerance", type=float, help="pick the smallest K whose curve is within T percentage points")
    t.add_argument("--grading-tolerance", type=float, action="append", metavar="PP",
                   help="print the smallest N whose mass passing at the sieves is within PP with these classes "
                        "(repeatable; default 5, 2, 1 and 0.5)")
    t.add_argument("--rule", default=DEFAULT_RULE)
    t.add_argument("--density", type=float, default=2600.0, help="particle density, kg/m^3")
    t.add_argument("--seed", type=int, default=1)
    cl = gs.add_parser("classify", help="USCS (ASTM D2487) and AASHTO (M 145) class from the grading alone")
    _add_table_args(cl)
    cl.add_argument("--json", action="store_true")
    pl = gs.add_parser("plot", help="grading curves, target against a sample")
    _add_table_args(pl)
    pl.add_argument("--radii", help="radii file from `gsd sample -o`")
    pl.add_argument("-o", "--output", required=True, help="PNG to write")

    r = sub.add_parser("render", help="write the solver deck of a scene (LAMMPS, or LIGGGHTS with engine.name), run nothing")
    r.add_argument("scene", nargs="?", help=READY_HELP)
    r.add_argument("--set", action="append", default=[], metavar="SECTION.KEY=VALUE")
    r.add_argument("--preset", help="named overrides applied before --set: paper or fast (docs/accuracy.md, Presets)")
    r.add_argument("-o", "--output", required=True, help="directory to write the deck into")
    r.add_argument("--force", action="store_true", help="write into an existing directory")

    u = sub.add_parser("run", help="render, run the solver (LAMMPS by default) to a stable specimen, measure it")
    u.add_argument("scene", nargs="?", help=READY_HELP)
    u.add_argument("--set", action="append", default=[], metavar="SECTION.KEY=VALUE")
    u.add_argument("--preset", help="named overrides applied before --set: paper or fast (docs/accuracy.md, Presets)")
    u.add_argument("--out", help="run directory (default runs/NAME)")
    u.add_argument("--np", type=int, default=1, help="MPI ranks")
    u.add_argument("--launcher", help="command prefix for --np > 1 (default 'mpirun -np {np}')")
    u.add_argument("--force", action="store_true", help="replace an existing run directory")
    u.add_argument("--quiet", action="store_true", help="no progress bar")
    u.add_argument("--no-plots", action="store_true", help=NO_PLOTS)
    u.add_argument("--resume", metavar="RUN_DIR", help="continue a stopped run (Ctrl-C, a killed solver, a reboot, "
                   "a cluster's time limit) from its last checkpoint, in its own directory")
    u.add_argument("--json", action="store_true", help="print the machine-readable summary as JSON, not the headline")
    _cluster_options(u, "render the run and write RUN_DIR/run.sbatch instead of running it")

    co = sub.add_parser("consolidate", help="bring a finished run's specimen to stresses ([consolidation]) in a new "
                                             "run directory")
    co.add_argument("run_dir", help="a finished, stable LAMMPS run directory (read, never written)")
    co.add_argument("--set", action="append", default=[], metavar="SECTION.KEY=VALUE",
                    help="the [consolidation] keys, e.g. --set consolidation.mode=oedometric "
                         "--set 'consolidation.stresses=[50e3, 100e3]'")
    co.add_argument("--preset", help="named overrides applied before --set")
    co.add_argument("--out", required=True, help="the new run directory")
    co.add_argument("--np", type=int, default=1, help="MPI ranks")
    co.add_argument("--launcher", help="command prefix for --np > 1 (default 'mpirun -np {np}')")
    co.add_argument("--force", action="store_true", help="replace an existing --out (the old one is renamed)")
    co.add_argument("--quiet", action="store_true", help="no progress bar")
    co.add_argument("--no-plots", action="store_true", help=NO_PLOTS)
    co.add_argument("--json", action="store_true", help="print the machine-readable summary as JSON, not the headline")

    st = sub.add_parser("study", help="run a parametric study file (studies/*.toml) and report it")
    st.add_argument("study", help="study TOML")
    st.add_argument("--scale", choices=["full", "quick"], default="full", help="quick: the study's [quick] settings")
    st.add_argument("--jobs", type=int, default=1, help="solver runs at once")
    st.add_argument("--quiet", action="store_true", help="no progress bar")
    st.add_argument("--no-plots", action="store_true", help=NO_PLOTS + " (the study's own figures are drawn)")
    _cluster_options(st, "render the points and write a Slurm array script instead")
    st.add_argument("--np", type=int, default=1, help="with --emit: MPI ranks (Slurm tasks) per point")
    st.add_argument("--collect", action="store_true", help="judge and measure points a cluster ran; write the report")

    li = sub.add_parser("limits", help="the densest and loosest packings this method makes of a soil: e_min, e_max")
    li.add_argument("scene_or_table", nargs="?", help="scene TOML, or a sieve-table CSV (the base scene's material)")
    li.add_argument("--set", action="append", default=[], metavar="SECTION.KEY=VALUE")
    li.add_argument("--preset", help="named overrides applied before --set: the step the specimens will be made at "
                                     "(paper or fast)")
    li.add_argument("--match-lab", action="store_true",
                    help="choose the rolling resistance whose loosest packing meets the laboratory's e_max "
                         "(material.e_min and e_max), and keep it for targeted runs of the soil")
    li.add_argument("--quiet", action="store_true", help="no progress lines from the cells")
    li.add_argument("--json", action="store_true", help="print the measured limits as JSON, not the lines")

    pp = sub.add_parser("paper", help="gather every study's finished points into one report against the paper")
    pp.add_argument("--scale", choices=["full", "quick"], default="full")

    e = sub.add_parser("export", help="a finished run's specimen for another code (yade, csv, lammps)")
    e.add_argument("run_dir")
    e.add_argument("--format", required=True, choices=["yade", "csv", "lammps"])
    e.add_argument("-o", "--output", required=True, help="file to write (never replaced without --force)")
    e.add_argument("--core", action="store_true", help="only the spheres whose centres lie in the core box")
    e.add_argument("--force", action="store_true")

    a = sub.add_parser("analyze", help="specimen metrics from a run directory or a sphere CSV")
    a.add_argument("run_dir", nargs="?")
    a.add_argument("--spheres", help="a specimen: CSV with x,y,z,r columns (m), or a LIGGGHTS/LAMMPS custom dump "
                   "with x y z radius (last frame)")
    a.add_argument("--box", type=float, nargs=5, metavar=("XMIN", "XMAX", "YMIN", "YMAX", "ZMIN"),
                   help="walled container of --spheres (default for a dump: its box bounds)")
    a.add_argument("--contacts", help="sievepack contact dump (dump local) belonging to a --spheres dump")
    a.add_argument("--metrics", metavar="OUT", help="where to write metrics.json (default: the run directory's, or "
                   "FILE.metrics.json beside --spheres)")
    a.add_argument("--json", action="store_true", help="print the summary as JSON, not the headline")
    a.add_argument("--no-plots", action="store_true", help=NO_PLOTS)
    a.add_argument("--contact-tolerance", type=float, default=1e-4, metavar="T",
                   help="--spheres without --contacts: spheres (and walls) closer than (r_i + r_j)(1 + T) touch "
                        "(default 1e-4, which absorbs coordinates rounded to 6 digits)")
    return p


def main(argv: list[str] | None = None) -> int:
    args = build_parser().parse_args(argv)
    handler = {"gsd": _cmd_gsd, "render": _cmd_render, "run": _cmd_run, "analyze": _cmd_analyze, "export": _cmd_export,
               "study": _cmd_study, "paper": _cmd_paper, "limits": _cmd_limits,
               "consolidate": _cmd_consolidate}[args.cmd]
    try:
        return handler(args)
    except USER_ERRORS as exc:
        print(f"sievepack: error: {exc}", file=sys.stderr)
        return 2
    except Interrupted as exc:
        print(f"sievepack: {exc}", file=sys.stderr)
        return 130
    except KeyboardInterrupt:  # outside a solver run: nothing half-written to explain
        print("sievepack: interrupted", file=sys.stderr)
        return 130
    except BrokenPipeError:  # output piped into head & co.
        sys.stderr.close()
        return 0


if __name__ == "__main__":
    sys.exit(main())

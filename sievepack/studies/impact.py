"""`make study-impact`: the impact check's estimate set against peak overlaps measured in real runs.

Each case of studies/impact.toml is run with output.peak_overlap = true into
runs/study-impact/CASE/ (finished cases are reused, whatever their verdict: a run that lost
spheres is a measurement too). Writes docs/impact.md and docs/impact.csv: per case the size
ratio, E, the fall and arrival speed, the predicted head-on peak overlap (fine sphere on its
support, over its radius), the largest sphere-wall overlap measured in any step (over the
sphere's own radius), their ratio, and whether every sphere was kept.
"""
from __future__ import annotations

import argparse
import csv
import json
import re
import sys
from concurrent.futures import ThreadPoolExecutor
from pathlib import Path

from sievepack.plan import deck_plan
from sievepack.errors import USER_ERRORS
from sievepack.scene import REPO, load_scene, read_toml
from sievepack.restart import run_or_reuse

STUDY = REPO / "studies" / "impact.toml"
COLUMNS = ["case", "size_ratio", "youngs_Pa", "release", "fall_m", "speed_m_s", "predicted_peak",
           "measured_peak_wall", "measured_over_predicted", "spheres_kept", "stable", "wall_s"]


def _slug(name: str) -> str:
    return re.sub(r"[^a-z0-9]+", "-", name.lower()).strip("-")


def load_cases(path: Path = STUDY) -> tuple[dict, list[dict]]:
    raw = read_toml(path, "study")
    common = list(raw["study"].get("set", []))  # every case's overrides, before its own
    cases = []
    for c in raw.get("case", []):
        scene = (path.parent / c["scene"]).resolve()
        cases.append({"name": c["name"], "scene": scene,
                      "set": common + list(c.get("set", [])) + ["output.peak_overlap=true",
                                                               f"scene.name=impact-{_slug(c['name'])}"]})
    return raw["study"], cases


def _finished(out: Path) -> dict | None:
    f = out / "metrics.json"
    return json.loads(f.read_text()) if f.exists() else None


def run_case(case: dict, root: Path) -> dict:
    out = root / _slug(case["name"])
    try:
        scene = load_scene(case["scene"], case["set"])
        plan = deck_plan(scene)  # the estimate as the code makes it now, for the run's own scene
    except USER_ERRORS as exc:
        return {"case": case["name"], "release": "-", "stable": False, "problem": str(exc)}
    metrics = run_or_reuse(case["scene"], case["set"], out, reuse=_finished)
    imp = plan["impact"]
    radii = plan["sizes"]["radii"]
    predicted = imp["peak_over_r_fine"]
    measured = (metrics.get("impact") or {}).get("measured_peak_wall")
    return {
        "case": case["name"], "size_ratio": max(radii) / min(radii),
        "youngs_Pa": scene["material"]["youngs_modulus"] * scene["material"]["stiffness_scale"],
        "release": scene["insertion"]["release"], "fall_m": imp["fall_m"],
        "speed_m_s": imp["speed_m_s"], "predicted_peak": predicted, "measured_peak_wall": measured,
        "measured_over_predicted": measured / predicted if predicted and measured is not None else None,
        "spheres_kept": metrics.get("n_particles") == plan["n"] if "n_particles" in metrics else None,
        "stable": bool(metrics.get("stable")), "wall_s": metrics.get("wall_s"),
        "problem": metrics.get("problem") or metrics.get("failed"),
    }


def _fmt(v, spec="{:.3g}") -> str:
    if v is None:
        return "n/a"
    if isinstance(v, bool):
        return "yes" if v else "no"
    return spec.format(v) if isinstance(v, float) else str(v)


def write_docs(study: dict, rows: list[dict], docs: Path) -> Path:
    docs.mkdir(parents=True, exist_ok=True)
    with open(docs / "impact.csv", "w", newline="") as fh:
        w = csv.DictWriter(fh, COLUMNS, extrasaction="ignore")
        w.writeheader()
        w.writerows(rows)
    lines = ["# The impact check against measured peak overlaps", "",
             "Rebuilt by `make study-impact JOBS=2` from studies/impact.toml "
             f"({study.get('engine_note', '')}); numbers also in impact.csv.", "",
             "- predicted: the check's head-on estimate, the smallest sphere's overlap with its support "
             "over its radius when a sphere of the largest class lands squarely on it (docs/physics.md, Impact check).",
             "- measured: the largest sphere-wall overlap over that sphere's radius in any step of the run "
             "(output.peak_overlap); sphere-sphere overlaps are not in it.",
             "- class size ratio: largest over smallest class radius (Table 2's 14 classes span 11.7 of its 16).", "",
             "| case | class size ratio | E (Pa) | release | fall (m) | speed (m/s) | predicted | measured | measured / predicted "
             "| all spheres kept | stable | wall (s) |",
             "|---|---|---|---|---|---|---|---|---|---|---|---|"]
    for r in rows:
        lines.append("| " + " | ".join([r["case"], _fmt(r["size_ratio"], "{:.1f}"), _fmt(r["youngs_Pa"], "{:.3g}"),
                                         r["release"], _fmt(r["fall_m"]), _fmt(r["speed_m_s"]),
                                         _fmt(r["predicted_peak"]), _fmt(r["measured_peak_wall"]),
                                         _fmt(r["measured_over_predicted"], "{:.2f}"), _fmt(r["spheres_kept"]),
                                         _fmt(r["stable"]), _fmt(r["wall_s"], "{:.0f}")]) + " |")
    problems = [r for r in rows if r.get("problem")]
    if problems:
        lines += ["", "Runs that did not end stable:", ""]
        lines += [f"- {r['case']}: {r['problem']}" for r in problems]
    out = docs / "impact.md"
    out.write_text("\n".join(lines) + "\n")
    return out


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(prog="python -m sievepack.studies.impact", description=__doc__.splitlines()[0])
    ap.add_argument("--jobs", type=int, default=1)
    args = ap.parse_args(argv)
    try:
        study, cases = load_cases()
        root = REPO / "runs" / study["name"]
        with ThreadPoolExecutor(max(1, args.jobs)) as pool:
            rows = list(pool.map(lambda c: run_case(c, root), cases))
        out = write_docs(study, rows, REPO / "docs")
    except USER_ERRORS as exc:
        print(f"sievepack: error: {exc}", file=sys.stderr)
        return 2
    print(f"wrote {out}")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())

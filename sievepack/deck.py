"""From a plan to the files of a deck: in.deposit, the batch files, plan.json, the resolved scene.

The plan itself (every number, checked) is :func:`sievepack.plan.deck_plan`; here it is only
rendered (templates/, whose filters format the numbers) and written.
"""
from __future__ import annotations

import hashlib
import json
import math
from pathlib import Path

from sievepack.batches import NoRoomError, place_batches
from sievepack.engines import ENGINES
from sievepack.errors import SievepackError
from sievepack.plan import deck_plan
from sievepack.scene import Scene, load_scene
from sievepack.templating import render


# keys a plan.json written before them lacks, at what they meant then: its deck renders as it did
PLAN_DEFAULTS = {"consolidation": None, "start": None, "checkpoint_s": None, "resume": None}


def render_deck(plan: dict) -> str:
    return render(ENGINES[plan["engine"]].template, **{**PLAN_DEFAULTS, **plan})


CHECKPOINT_MARKS = ("# <checkpoint>", "# </checkpoint>")
# Layout commands that decide which rank computes a pair and what it sends, not what is computed: like the
# number of ranks (a command-line choice), they reorder floating-point sums and so give another realisation of
# the same physics (docs/bench.md, The graded step). The digest reads each as the command the decks had before
# it, so a record made before it stays valid and every other deck's digest is what it was.
LAYOUT_AS_BEFORE = {"newton on off": "newton          off",
                    "comm_modify mode multi reduce/multi": "comm_modify     mode multi"}


def deck_digest(deck: str) -> str:
    """SHA-256 of a deck's commands: comment and blank lines left out, and the checkpoint blocks
    (templates/common/checkpoint.lmp.j2, between CHECKPOINT_MARKS), which write files and change no physics;
    the parallel layout's commands read as before them (LAYOUT_AS_BEFORE)."""
    lines, inside = [], False
    for ln in deck.splitlines():
        mark = ln.strip()
        if mark.startswith(CHECKPOINT_MARKS[0]):
            inside = True
        elif mark.startswith(CHECKPOINT_MARKS[1]):
            inside = False
        elif mark and not mark.startswith("#") and not inside:
            lines.append(LAYOUT_AS_BEFORE.get(" ".join(mark.split()), ln.rstrip()))
    return hashlib.sha256("\n".join(lines).encode()).hexdigest()


def batch_files(plan: dict) -> dict[str, str]:
    """File name -> text of each batch's create_atoms file (positions drawn by sievepack.batches)."""
    ins, dist = plan["ins"], plan["dist"]
    radii = [c["radius"] for c in dist["classes"]]
    region = (ins["xlo"], ins["xhi"], ins["ylo"], ins["yhi"], ins["zlo"], ins["zhi"])
    out = {}
    interval_s = plan["interval_steps"] * plan["dt"]
    above_bed = ins["release"] == "above_bed"
    try:
        # released above the bed, each batch starts above every sphere there, falling ones included
        drawn = place_batches(plan["grading"]["batch_class_counts"], radii, region, ins["seed"],
                              math.inf if above_bed else interval_s, plan["fall_accel"])
    except NoRoomError as exc:
        if not exc.crowded:
            raise SievepackError(f"{plan['source']}: {exc}") from None
        raise SievepackError(
            f"{plan['source']}: {exc}. Each batch takes {plan['clearance_s']:.4g} s to fall clear of the insertion "
            f"region and a new one comes every {interval_s:.4g} s, so there is no room left for it: set "
            f"insertion.interval_s >= {plan['clearance_s'] * 1.001:.4g} (or interval_steps >= "
            f"{math.ceil(plan['clearance_s'] / plan['dt'])}), or lower insertion.batch_percent") from None
    for b, (types, centres) in enumerate(drawn, start=1):
        spheres = [{"type": int(t) + 1, "x": x, "y": y, "z": z} for t, (x, y, z) in zip(types, centres)]
        out[f"batches/batch_{b}.lmp"] = render("common/batch.lmp.j2", b=b, n_batches=len(drawn), spheres=spheres,
                                               classes=dist["classes"], density=plan["density"],
                                               groups=ENGINES[plan["engine"]].class_groups, above_bed=above_bed)
    return out


RUN_RESULTS = ("atoms.dump", "metrics.json", "manifest.json") + tuple(e.log for e in ENGINES.values())


def render_scene(scene_path, overrides=None, out=None, force: bool = False) -> Path:
    """Render a scene's deck into ``out`` (deck, batch files, resolved scene, plan); nothing is run."""
    scene = load_scene(scene_path, overrides)
    plan = deck_plan(scene)
    out = Path(out)
    if out.exists() and not out.is_dir():
        raise SievepackError(f"{out}: exists and is not a directory; -o names the directory to render into")
    if out.exists() and any(out.iterdir()) and not force:
        raise SievepackError(f"{out}: exists and is not empty; choose another directory or pass --force")
    results = [name for name in RUN_RESULTS if (out / name).exists()]
    if results:  # a new deck and plan beside old dumps would no longer describe them
        raise SievepackError(f"{out}: holds a run's results ({', '.join(results)}); --force only re-renders a deck "
                             f"directory, so render elsewhere")
    files = deck_files(scene, plan)  # everything is drawn and rendered before anything is written
    try:
        out.mkdir(parents=True, exist_ok=True)
        write_files(out, files)
    except OSError as exc:
        raise SievepackError(f"{out}: cannot write the deck ({exc.strerror})") from None
    return out


def deck_files(scene: Scene, plan: dict) -> dict[str, str]:
    """Every file of a rendered deck, name -> text: in.deposit, batches/, plan.json, scene.resolved.toml."""
    files = {"in.deposit": render_deck(plan)}
    files.update(batch_files(plan))
    files["plan.json"] = json.dumps(plan, indent=2)
    files["scene.resolved.toml"] = resolved_toml(scene)
    return files


def write_files(out: Path, files: dict[str, str]) -> None:
    for name, text in files.items():
        path = out / name
        path.parent.mkdir(parents=True, exist_ok=True)
        path.write_text(text)


def write_deck(out: Path, scene: Scene, plan: dict) -> None:
    write_files(out, deck_files(scene, plan))


def resolved_toml(scene: Scene) -> str:
    """The scene with every default filled in, as TOML (None values are left out)."""
    lines = [f"# resolved from {scene.source}"]
    for section, keys in scene.values.items():
        lines.append(f"\n[{section}]")
        for key, value in keys.items():
            if value is None:
                continue
            lines.append(f"{key} = {_toml_value(value)}")
    return "\n".join(lines) + "\n"


def _toml_value(v) -> str:
    if isinstance(v, bool):
        return "true" if v else "false"
    if isinstance(v, (int, float)):
        return repr(v)
    if isinstance(v, str):
        return json.dumps(v)
    if isinstance(v, list):
        return "[" + ", ".join(_toml_value(x) for x in v) + "]"
    if isinstance(v, dict):
        return "{" + ", ".join(f"{k} = {_toml_value(x)}" for k, x in v.items()) + "}"
    raise TypeError(type(v))

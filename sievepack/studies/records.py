"""Study records: what a finished run leaves in git, so a study outlives the machine it ran on.

runs/ is not committed. Each finished run of a study therefore leaves a record in a JSON file under
docs/: what the study reads of it (a row, or the run's metrics), the resolved scene, and a digest of
the deck's commands. A fresh clone reuses a record while the scene and the deck it would render now
are the same, and reruns the point otherwise. Records are written as runs finish, so a study cut
short keeps what it did and the next session, on any machine, goes on from there.

One record file holds a mapping KEY -> record; each record has ``scene`` (the resolved scene as
TOML, comment lines left out), ``deck_sha256``, ``recorded`` (the date the run finished) and what
the study keeps (``row`` for the accuracy study, ``metrics`` and overlays for the paper's studies).
"""
from __future__ import annotations

import hashlib
import json
import time
from pathlib import Path

from sievepack.deck import deck_digest, render_deck
from sievepack.plan import deck_plan
from sievepack.runner import run_lock, same_physics
from sievepack.scene import REPO

# what a record keeps of metrics.json: everything but this machine's paths to the run's own files
MACHINE_KEYS = ("run_dir", "vtk", "plots", "report")


def read(path: Path) -> dict:
    return json.loads(path.read_text()) if path.exists() else {}


def write(path: Path, records: dict) -> Path:
    """Write every record, sorted by key (one file, rewritten whole: a run's record is never half there). Two
    studies at once (two points run in two terminals) each hold only the records they read at their start and
    made since, so the file is read again under a lock and these merged into it: neither drops the other's."""
    with run_lock(path):  # the lock file beside it, as for a run directory
        merged = {**read(path), **records}
        tmp = path.with_suffix(path.suffix + ".tmp")
        tmp.write_text(json.dumps(dict(sorted(merged.items())), indent=1) + "\n")
        tmp.replace(path)
    return path


def scene_digest(scene) -> str:
    """The digest of the deck the scene renders now."""
    return deck_digest(render_deck(deck_plan(scene)))


def still_valid(rec: dict | None, scene) -> bool:
    """A record stands for the run a study would make now: the same resolved scene and deck commands."""
    return bool(rec) and same_physics(rec["scene"], scene) and rec.get("deck_sha256") == scene_digest(scene)


def superseded(rec: dict | None, scene) -> bool:
    """A record of this very scene made by an earlier deck of it: not reused (its study reruns the point)
    but kept, and shown by the reports marked SUPERSEDED_MARK, until the point is rerun."""
    return bool(rec) and same_physics(rec["scene"], scene) and rec.get("deck_sha256") != scene_digest(scene)


SUPERSEDED_MARK = "\u2020"  # a dagger
SUPERSEDED_NOTE = (
    "\u2020: made by an earlier deck of the same scene (records.superseded): the deck's commands have changed "
    "since (on 2026-12-21 an above-bed batch began to wait for a sphere thrown above the tallest bed the domain "
    "holds, where it had been created at that height). Kept and shown, not reused: its study reruns the point. "
    "A run in which no batch met that height is the same under both decks: every such record rerun so far "
    "came back identical to the last digit (docs/studies.md, Records made before a deck change).")


def new_record(run_dir: Path, **kept) -> dict | None:
    """The record of the finished run in ``run_dir`` with what the study keeps of it (``kept``); None when
    the run left no resolved scene or deck (a scene refused before it ran)."""
    scene, deck = run_dir / "scene.resolved.toml", run_dir / "in.deposit"
    if not scene.exists() or not deck.exists():
        return None
    finished = (run_dir / "metrics.json").stat().st_mtime if (run_dir / "metrics.json").exists() else time.time()
    # comment lines left out: they name the machine's path of the scene file and carry no value
    text = "".join(ln for ln in scene.read_text().splitlines(keepends=True) if not ln.lstrip().startswith("#"))
    return {**kept, "scene": text, "deck_sha256": deck_digest(deck.read_text()),
            "recorded": time.strftime("%Y-%m-%d", time.localtime(finished))}


# A run whose solver had under 1/SHARED of its ranks' CPUs waited for other work on the machine
SHARED = 1.2


def quoted_time(metrics: dict) -> dict:
    """``wall_s`` as a study quotes a run's time, with ``wall_s_note`` when it is not the wall clock: a run
    that shared the machine (its solver's CPU time over its ranks under 1/SHARED of its wall time) is
    quoted by that CPU time, so that points run side by side or on a loaded machine compare by their work.
    Runs recorded before the runner measured CPU time keep their wall time."""
    wall, cpu, ranks = metrics.get("wall_s"), metrics.get("solver_cpu_s"), metrics.get("solver_ranks") or 1
    if not wall or not cpu or wall <= SHARED * cpu / ranks or metrics.get("wall_s_note"):
        return {}
    return {"wall_s": cpu / ranks,
            "wall_s_note": f"ran beside other work on the machine: wall_s is the solver's CPU time over its {ranks} "
                           f"rank(s); the wall clock read {wall:.0f} s"}


def portable_metrics(metrics: dict) -> dict:
    """A run's metrics.json as a record keeps it: no path of this machine (the sieve table's relative to
    the repository), and its time as quoted_time gives it."""
    kept = {k: v for k, v in metrics.items() if k not in MACHINE_KEYS}
    kept.update(quoted_time(kept))
    gsd = kept.get("gsd")
    if isinstance(gsd, dict) and gsd.get("table"):
        table = Path(gsd["table"]).resolve()
        kept["gsd"] = {**gsd, "table": str(table.relative_to(REPO)) if table.is_relative_to(REPO) else str(table)}
    return kept


def record_files(beside: Path | None = None) -> list[Path]:
    """Every study's record file in the repository (docs/*-runs.json, docs/paper/records/*.json), and
    those in the folder of ``beside`` (a study's own records) where that is elsewhere."""
    docs = REPO / "docs"
    files = sorted(docs.glob("*-runs.json")) + sorted((docs / "paper" / "records").glob("*.json"))
    if beside is not None:
        pattern = "*-runs.json" if Path(beside).name.endswith("-runs.json") else "*.json"
        files += [f for f in sorted(Path(beside).parent.glob(pattern)) if f not in files]
    return files


def find(scene, own: dict | None, exclude: Path | None = None) -> dict | None:
    """``own`` (a study's record of the point) while it still stands for a run of ``scene``, else
    find_metrics; the deck is rendered once for both."""
    digest = scene_digest(scene)
    if own and own.get("deck_sha256") == digest and same_physics(own["scene"], scene):
        return own
    return find_metrics(scene, exclude, digest)


def find_metrics(scene, exclude: Path | None = None, digest: str | None = None) -> dict | None:
    """A record of any study but the one in ``exclude`` (its own file, whose folder is searched too) that
    still stands for a run of ``scene`` and keeps its metrics, or None: one run serves every study that
    asks for the same physics and deck. ``digest``: the scene's deck digest, where the caller has it."""
    digest = digest or scene_digest(scene)
    for f in record_files(exclude):
        if exclude is not None and f.resolve() == Path(exclude).resolve():
            continue
        for rec in read(f).values():
            if isinstance(rec, dict) and rec.get("metrics") and rec.get("deck_sha256") == digest \
                    and same_physics(rec["scene"], scene):
                return rec
    return None

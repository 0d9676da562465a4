"""Reading what LIGGGHTS printed: sievepack's markers, thermo history, warnings and errors.

The deck prints one marker per event, each a line starting with ``SIEVEPACK``:
``BATCH i OF n``, ``CHECK step S S_c X``, ``STABLE`` / ``NOT STABLE``, ``FINAL step S spheres N S_c X``;
under the above-bed release ``RELEASE i BED Z REGION Z``, ``WAIT batch i top Z`` (the batch waits for a
sphere above the tallest bed the domain holds) and ``CAP batch i top Z after W waits`` (it never came
down: the run ends there); with [consolidation], ``CONSOLIDATION BEGINS``, per level ``LEVEL i CHECK step S S_c X
szz Z sxx X syy Y lid H box LX LY`` (boundary stresses, Pa; the lid's height and the box, m), ``LEVEL i REACHED
step S`` or ``LEVEL i NOT REACHED step S``, ``LEVEL NN SAVED step S box LX LY lid H`` (levels/NN written; 00 is
the deposited specimen) and ``CONSOLIDATED``; and, last of all, ``END`` (the end-of-run marker: without it the
run did not finish).
"""
from __future__ import annotations

import json
import math
import re
from dataclasses import dataclass, field
from pathlib import Path

BATCH_RE = re.compile(r"^SIEVEPACK BATCH (\d+) OF (\d+)")
CHECK_RE = re.compile(r"^SIEVEPACK CHECK step (\d+) S_c (\S+)")
WAIT_RE = re.compile(r"^SIEVEPACK WAIT batch (\d+) top (\S+)")
CAP_RE = re.compile(r"^SIEVEPACK CAP batch (\d+) top (\S+) after (\d+) waits")
FINAL_RE = re.compile(r"^SIEVEPACK FINAL step (\d+) spheres (\d+) S_c (\S+)")
LEVEL_CHECK_RE = re.compile(r"^SIEVEPACK LEVEL (\d+) CHECK step (\d+) S_c (\S+) szz (\S+) sxx (\S+) syy (\S+) "
                            r"lid (\S+) box (\S+) (\S+)(?: falling (\S+))?")
LEVEL_END_RE = re.compile(r"^SIEVEPACK LEVEL (\d+) (REACHED|NOT REACHED) step (\d+)")
LEVEL_SAVED_RE = re.compile(r"^SIEVEPACK LEVEL (\d+) SAVED step (\d+) box (\S+) (\S+) lid (\S+)")
# a checkpoint's marker (`sievepack run --resume` reads the files themselves; the marker tells where to cut the log)
CHECKPOINT_RE = re.compile(r"^SIEVEPACK CHECKPOINT step (\d+) phase (\S+) index (\S+) file (\S+)")
STOPPED_RE = re.compile(r"^SIEVEPACK STOPPED step (\d+)")
LOST_RE = re.compile(r"Lost atoms: original (\d+) current (\d+)")
LOOP_RE = re.compile(r"^Loop time of (\S+) on (\d+) procs for (\d+) steps")
NBUILD_RE = re.compile(r"^(Neighbor list|Dangerous) builds = (\d+)")
# the run's timing breakdown: LIGGGHTS "Neigh time (%) = 0.12 (3.4)", LAMMPS "Neigh | min | avg | max | ..."
SECTION_RE = re.compile(r"^(Pair|Neigh|Comm|Modify)\s+(?:time \(%\) = (\S+)|\|\s*\S+\s*\|\s*(\S+)\s*\|)")
PHASES = ("batches", "landing", "settling", "consolidation", "final")
PHASE_KEYS = ("wall_s", "steps", "runs", "neighbor_builds", "dangerous_builds", "pair_s", "neigh_s", "comm_s", "modify_s")
THERMO_HEADER = ["Step", "Time", "Atoms", "KinEng"]  # then ncontacts and sc, names cut by LIGGGHTS


@dataclass
class LogSummary:
    batches_done: int = 0
    batches_total: int = 0
    checks: list = field(default_factory=list)  # (step, S_c)
    history: list = field(default_factory=list)  # (step, time, atoms, ke, contacts, S_c)
    stable: bool | None = None
    final_step: int | None = None
    final_atoms: int | None = None
    final_sc: float | None = None
    ended: bool = False
    waits: list = field(default_factory=list)  # (batch, the highest sphere top then, m): one per wait
    cap: tuple | None = None  # (batch, top, waits): the bed stayed above the tallest the domain holds
    errors: list = field(default_factory=list)
    warnings: list = field(default_factory=list)
    lost_atoms: bool = False
    timestep_warnings: list = field(default_factory=list)
    nan: bool = False
    returncode: int = 0
    # [consolidation]: per level index (0: the deposited specimen), its checks (step, S_c, s_zz, s_xx, s_yy, lid
    # height, box lx, ly), whether it was reached, and where it was saved (step, lx, ly, lid height)
    level_checks: dict = field(default_factory=dict)
    level_reached: dict = field(default_factory=dict)
    level_saved: dict = field(default_factory=dict)
    consolidation: str | None = None  # None, "begun" or "done"
    stopped: int | None = None  # the step the deck stopped at because the file STOP exists
    level_wall_s: dict = field(default_factory=dict)  # level -> wall s (set by the runner, not the log)
    cpu_s: float | None = None  # the solver's CPU time, all its processes (set by the runner, not the log)
    # Per phase: solver loop time (s), steps, runs, neighbour-list builds (dangerous ones: an atom
    # moved more than half the skin between builds) and the time in pair forces, neighbour lists,
    # communication and fixes (s; LIGGGHTS has no Modify line, its fixes are in "Other"). Phases:
    # batches (the runs that insert), landing (the wait for the last batch), settling (the S_c
    # checks), final (the step that writes the dumps).
    phases: dict = field(default_factory=lambda: {p: {k: 0.0 if k.endswith("_s") else 0 for k in PHASE_KEYS}
                                                  for p in PHASES})


def _float(text: str) -> float:
    try:
        return float(text)
    except ValueError:
        return math.nan


def parse_log(text: str) -> LogSummary:
    """Summarise a LIGGGHTS screen or log.liggghts text written by a sievepack deck."""
    s = LogSummary()
    in_thermo, width, landed, ph, phase = False, 6, False, None, None
    # The solver resets its build counters only when a run sets up (pre yes: the batch runs and the
    # final step); the landing and settling runs (pre no) report totals since the last reset.
    since_setup = {"neighbor_builds": 0, "dangerous_builds": 0}
    for raw in text.splitlines():
        line = raw.strip()
        if not line:
            continue
        if line.startswith("SIEVEPACK"):
            in_thermo = False
            if m := BATCH_RE.match(line):
                s.batches_done, s.batches_total = int(m.group(1)), int(m.group(2))
            elif m := CHECK_RE.match(line):
                s.checks.append((int(m.group(1)), _float(m.group(2))))
            elif line == "SIEVEPACK STABLE":
                s.stable = True
            elif line.startswith("SIEVEPACK NOT STABLE"):
                s.stable = False
            elif m := FINAL_RE.match(line):
                s.final_step, s.final_atoms, s.final_sc = int(m.group(1)), int(m.group(2)), _float(m.group(3))
            elif m := WAIT_RE.match(line):
                s.waits.append((int(m.group(1)), _float(m.group(2))))
            elif m := CAP_RE.match(line):
                s.cap = (int(m.group(1)), _float(m.group(2)), int(m.group(3)))
            elif m := LEVEL_CHECK_RE.match(line):
                s.level_checks.setdefault(int(m.group(1)), []).append(
                    (int(m.group(2)),) + tuple(_float(m.group(k)) for k in range(3, 10))
                    + (int(float(m.group(10))) if m.group(10) else None,))
            elif m := LEVEL_END_RE.match(line):
                s.level_reached[int(m.group(1))] = m.group(2) == "REACHED"
            elif m := LEVEL_SAVED_RE.match(line):
                s.level_saved[int(m.group(1))] = (int(m.group(2)),) + tuple(_float(m.group(k)) for k in range(3, 6))
            elif m := STOPPED_RE.match(line):
                s.stopped = int(m.group(1))
            elif line == "SIEVEPACK CONSOLIDATION BEGINS":
                s.consolidation = "begun"
            elif line == "SIEVEPACK CONSOLIDATED":
                s.consolidation = "done"
            elif line == "SIEVEPACK END":
                s.ended = True
            continue
        if m := LOOP_RE.match(line):
            # Each run's loop belongs to the phase the markers say it is in: a batch run is followed
            # by its BATCH marker, the landing run by nothing, each settling run by a CHECK marker.
            if s.consolidation == "begun":
                phase = "consolidation"
            elif s.final_step is not None or s.stable is not None:
                phase = "final"
            elif s.checks:
                phase = "settling"
            elif s.batches_total and s.batches_done == s.batches_total and landed:
                phase = "settling"
            elif s.batches_total and s.batches_done == s.batches_total:
                phase, landed = "landing", True
            else:
                phase = "batches"
            ph = s.phases[phase]
            ph["wall_s"] += _float(m.group(1))
            ph["steps"] += int(m.group(3))
            ph["runs"] += 1
            continue
        if ph is not None and (m := NBUILD_RE.match(line)):
            key, total = "neighbor_builds" if m.group(1) == "Neighbor list" else "dangerous_builds", int(m.group(2))
            ph[key] += total if phase in ("batches", "final") else max(total - since_setup[key], 0)
            since_setup[key] = total
            continue
        if ph is not None and (m := SECTION_RE.match(line)):
            ph[m.group(1).lower() + "_s"] += _float(m.group(2) or m.group(3))
            continue
        parts = line.split()
        if parts[:4] == THERMO_HEADER and len(parts) in (6, 7, 8):  # then spheres in flight, the bed's top
            in_thermo, width = True, len(parts)
            continue
        if in_thermo and len(parts) == width and parts[0].isdigit():
            row = (int(parts[0]), _float(parts[1]), int(float(parts[2])), _float(parts[3]), _float(parts[4]), _float(parts[5]))
            if any(isinstance(v, float) and not math.isfinite(v) for v in row):
                s.nan = True
            if s.history and s.history[-1][0] == row[0]:
                s.history[-1] = row  # a run repeats the previous run's last line
            else:
                s.history.append(row)
            continue
        if line.startswith("ERROR"):
            s.errors.append(line)
        elif line.startswith("WARNING"):
            s.warnings.append(line)
            low = line.lower()
            lost = LOST_RE.search(line)
            if lost and lost.group(1) != lost.group(2):  # LIGGGHTS also warns with equal counts while inserting
                s.lost_atoms = True
            if "time-step" in low or "timestep" in low or "rayleigh" in low or "hertz" in low:
                s.timestep_warnings.append(line)
        elif "nan" in line.lower().split():
            s.nan = True
    for _, v in s.checks:
        if not math.isfinite(v):
            s.nan = True
    return s


def run_output_text(run_dir) -> str:
    """What the solver printed for a run, resumes included: stdout.txt, then each `--resume`'s output
    (manifest.json's ``resumed``), each cut at the checkpoint the next one went on from, so that what a killed
    solver did after its last checkpoint (done again by the resume) is not read twice."""
    run_dir = Path(run_dir)
    try:
        resumes = json.loads((run_dir / "manifest.json").read_text()).get("resumed") or []
    except (OSError, ValueError):
        resumes = []
    chain = [["stdout.txt", None]]  # output, lines kept (None: all)
    for r in resumes:
        names = [c[0] for c in chain]
        k = names.index(r["from_output"]) if r.get("from_output") in names else len(chain) - 1
        chain = chain[:k + 1]
        chain[k][1] = r.get("from_line")
        chain.append([r["output"], None])
    texts = []
    for name, keep in chain:
        path = run_dir / name
        if path.exists():
            lines = path.read_text(errors="replace").splitlines(keepends=True)
            texts.append("".join(lines if keep is None else lines[:keep]))
    return "".join(texts)


def histogram_peak(text: str) -> tuple[float, int] | None:
    """Largest value and its block's step in a fix ave/histo file (rows: step, bins, count, missing, min, max).

    None when no block holds a value (the file of a run that never reached its first block).
    """
    best = None
    for line in text.splitlines():
        parts = line.split()
        if len(parts) != 6 or line.startswith("#"):
            continue  # comments and the per-bin rows (4 columns)
        step, count, top = int(parts[0]), float(parts[2]), _float(parts[5])
        if count > 0 and math.isfinite(top) and (best is None or top > best[0]):
            best = (top, step)
    return best

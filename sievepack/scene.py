"""Scene files (TOML): defaults, `--set` overrides, and validation with messages that name the key.

A scene is data, never commands: every value is checked against a fixed schema (numbers
are numbers in range, names come from fixed sets, paths are resolved), so nothing a
scene says can reach the deck as text of its own. Defaults are the paper's base case
(Dang & Meguid, Tables 1 and 3). All quantities are SI: metres, seconds, kg, Pa;
angles in degrees (keys end in ``_deg``).
"""
from __future__ import annotations

import copy
import math
import os
import re
import sys
from dataclasses import dataclass
from pathlib import Path
from typing import Any, Callable

if sys.version_info >= (3, 11):
    import tomllib
else:  # pragma: no cover
    import tomli as tomllib

from sievepack.engines import ENGINES
from sievepack.errors import SievepackError

REPO = Path(__file__).resolve().parent.parent


def _ready_scenes_dir() -> Path:
    """scenes/ beside the package in a source tree (and an editable install); sievepack/scenes/ in an installed
    one (pyproject.toml installs scenes/ and the tables they name, data/, as sievepack.scenes and sievepack.data)."""
    package = Path(__file__).resolve().parent
    source = package.parent / "scenes"
    return source if source.is_dir() else package / "scenes"


READY_SCENES = _ready_scenes_dir()


def ready_scene(name: str) -> Path | None:
    """A ready scene by name (`table2-demo` or `table2-demo.toml`), for a scene path that names no file."""
    if Path(name).name != name:  # a path with a directory is the user's file, or none
        return None
    found = READY_SCENES / (name if name.endswith(".toml") else f"{name}.toml")
    return found if found.is_file() else None


def work_dir() -> Path:
    """Where a run's runs/ goes (its run directory, the calibration and limits caches): the directory sievepack
    is run from, or SIEVEPACK_WORK; never the installed package's own folder."""
    return Path(os.environ.get("SIEVEPACK_WORK") or Path.cwd())


def shown(path) -> str:
    """A path as sievepack prints it: relative to work_dir() when inside it."""
    p, home = Path(path), work_dir()
    return str(p.relative_to(home)) if p.is_relative_to(home) else str(p)
_NAME_RE = re.compile(r"[A-Za-z0-9][A-Za-z0-9_.-]{0,63}")

def _within(lo, hi):
    """A range a physical value must lie in: a value outside is a unit slip or a typo, not a scene."""
    def check(v):
        return None if lo <= v <= hi else f"must be within {lo:g}..{hi:g}"
    check.rule = f"{lo:g}..{hi:g}"
    return check


def _pos(v):
    return None if v > 0 else "must be > 0"


def _nonneg(v):
    return None if v >= 0 else "must be >= 0"


def _pct(v):
    return None if 0 < v <= 100 else "must be in (0, 100]"


def _poisson(v):
    return None if 0 <= v <= 0.5 else "must be within [0, 0.5]"


def _friction(v):
    return None if 0 <= v < 90 else "must be within [0, 90) degrees"


def _unit_interval(v):
    return None if 0 <= v < 1 else "must be within [0, 1)"


def _fraction_dt(v):
    return None if 0 < v <= 1 else "must be within (0, 1]"


def _name(v):
    return None if _NAME_RE.fullmatch(v) else "must be 1-64 letters, digits, '_', '-' or '.', starting with a letter or digit"


# the rule each check enforces, as docs/scene-keys.md prints it
for _check, _rule in ((_pos, "> 0"), (_nonneg, ">= 0"), (_pct, "(0, 100]"), (_poisson, "[0, 0.5]"),
                      (_friction, "[0, 90) deg"), (_unit_interval, "[0, 1)"), (_fraction_dt, "(0, 1]"),
                      (_name, "1-64 of A-Z a-z 0-9 _ - .")):
    _check.rule = _rule

# section -> key -> (default, kind, check, description); kind is float|int|bool|str|path|rows|list|choice:a|b.
SCHEMA: dict[str, dict[str, tuple[Any, str, Callable[[Any], str | None] | None, str]]] = {
    "scene": {
        "name": ("base", "str", _name, "run name; the run directory is runs/NAME"),
    },
    "engine": {
        "name": ("lammps", "choice:" + "|".join(ENGINES), None,
                 "solver: " + " or ".join(f"{e.name} ({e.title})" for e in ENGINES.values()) + "; one module each in sievepack/engines/"),
        "pair_style": ("auto", "choice:auto|granular", None,
                       "LAMMPS pair style: auto (default) takes gran/hooke/history where every sphere pair has one "
                       "law (a one-class bed; the same law at 0.4 of the cost), else granular; granular forces the "
                       "general style (docs/physics.md, Two engines)"),
    },
    "box": {
        "width": (1.0, "float", _within(1e-6, 1e3), "footprint along x, m"),
        "depth": (0.3, "float", _within(1e-6, 1e3), "footprint along y, m"),
        "height": (None, "float", _within(1e-6, 1e4), "domain height, m, closed by a lid (default: one largest diameter above the insertion region); under the above-bed release it also sets the tallest bed a batch is released over (a batch waits while a sphere is above it)"),
        "sides": ("walls", "choice:walls|periodic", None, "side boundaries: frictional walls or periodic"),
    },
    "gsd": {
        "table": (None, "path", None, "sieve-table CSV, relative to the scene file"),
        "rows": (None, "rows", None, "inline sieve table: [{size_mm = .., passing = ..}, ...] or [[size, passing], ...]"),
        "units": (None, "choice:mm|m|in", None, "unit of plain sizes in the table"),
        "normalize": (False, "bool", None, "rescale a curve whose coarsest sieve passes less than 100 %"),
        "radius": (None, "float", _within(1e-8, 10.0), "mono-sized spheres of this radius, m"),
        "mix_radii": (None, "list", None, "two-size (or more) mix: radii, m"),
        "mix_number_fractions": (None, "list", None, "number fraction of each mix radius (sum 1)"),
        "scale": (1.0, "float", _within(1e-3, 1e4), "multiply every sieve size by this factor (an upscaled model of the soil)"),
        "rule": ("uniform-diameter", "choice:paper|uniform-diameter|uniform-mass", None, "mass-number conversion rule"),
        "classes": (None, "int", _pos, "number of size classes K for a sieve table"),
        "tolerance": (5.0, "float", _pos, "pick the smallest K whose mass-passing staircase is within this many percentage points"),
    },
    "particles": {
        "count": (5000, "int", _within(1, 1e7), "number of spheres N"),
        "target_height": (None, "float", _pos, "instead of count: fill to about this bed height, m"),
    },
    "material": {
        "density": (2600.0, "float", _within(1.0, 1e5), "particle density, kg/m^3"),
        "youngs_modulus": (15e6, "float", _within(1e3, 1e13), "Young's modulus E, Pa"),
        "poisson": (0.5, "float", _poisson, "Poisson entry (YADE: ks/kn of particle contacts)"),
        "friction_deg": (18.0, "float", _friction, "particle friction angle, degrees"),
        "deposition_friction_deg": (None, "float", _friction,
                                    "friction angle between spheres while they are deposited (mu_dep); the bed is "
                                    "then settled again with friction_deg, so the specimen ends with its own "
                                    "material (default: friction_deg throughout). `[target]` chooses it unless given"),
        "wall_poisson": (0.2, "float", _poisson, "box Poisson entry (ks/kn contribution of the walls)"),
        "wall_friction_deg": (0.0, "float", _friction, "box friction angle, degrees"),
        "damping": (0.2, "float", _unit_interval, "YADE local damping coefficient alpha (Table 1's force damping)"),
        "damping_model": ("local", "choice:local|restitution", None,
                          "local (default): YADE's local damping itself, every force component scaled by "
                          "(1 - alpha sign(f v)), no contact dashpots; LAMMPS also damps the torques (fix "
                          "damping/cundall), LIGGGHTS only the forces (docs/physics.md, Damping). restitution: contact "
                          "dashpots with e = sqrt((1-alpha)/(1+alpha)) instead, cheaper but partly crystalline "
                          "on mono-sized spheres"),
        "stiffness_scale": (1.0, "float", _within(1e-6, 1e6), "multiply E (and so every stiffness) by this factor"),
        "rolling_friction": (0.0, "float", _within(0.0, 10.0),
                             "rolling resistance mu_r, dimensionless: a torque against the relative rolling of two "
                             "spheres (and of a sphere on a wall), bounded by mu_r |F_n| R_eff, R_eff = ri rj/(ri + rj) "
                             "(r at a wall); the usual DEM proxy for the interlocking of angular grains. 0 (default): "
                             "none, the decks stay as they were. LAMMPS `rolling sds`, LIGGGHTS `rolling_friction "
                             "epsd2` (docs/physics.md, Rolling resistance)"),
        "rolling_stiffness": (1.0, "float", _within(1e-3, 1e3),
                              "LAMMPS only: the rolling spring k_roll over the pair's tangential stiffness kt "
                              "(the time step bound includes it)"),
        "rolling_damping": (None, "float", _within(0.0, 1.0),
                            "LAMMPS only: a rolling dashpot gamma_roll as a fraction of its critical value "
                            "2 sqrt(k_roll I_eff / R_eff^2). Default: 0.5 where the step is time.dt_fraction <= 0.15 "
                            "(the paper preset's 0.1), none at larger steps (the fast preset's 0.2) or with time.dt "
                            "given: integrated explicitly the dashpot chatters there and the bed never settles, so a "
                            "dashpot given above 0.15 is refused; LIGGGHTS' epsd2 has none"),
        "e_min": (None, "float", _within(0.0, 10.0), "laboratory minimum void ratio, for the relative density D_r"),
        "e_max": (None, "float", _within(0.0, 10.0), "laboratory maximum void ratio, for the relative density D_r"),
    },
    "target": {
        "porosity": (None, "float", _unit_interval, "make the specimen at this bulk (core-box) porosity"),
        "void_ratio": (None, "float", _pos, "instead: at this void ratio e = n / (1 - n)"),
        "relative_density": (None, "float", _pct,
                             "instead: at this relative density D_r, percent, from material.e_min and e_max"),
        "tolerance": (0.005, "float", _pos, "in porosity: the achieved value must lie within its 95 % interval "
                                            "plus this of the target, or the run exits 3"),
        "attempts": (3, "int", _within(1, 6),
                     "full runs at most: when one is off by more than the tolerance, the scene runs again, the "
                     "control corrected by the offset between the run and its calibration cell, then along the "
                     "line through the last two runs (each miss kept beside it as NAME.attempt-K)"),
        "arrival": ("auto", "choice:auto|free|scene", None,
                    "may the calibration change how batches arrive (the release, drop height, gap) as well as the "
                    "deposition friction? free: yes, within the impact check; scene: no, the scene's arrival stays; "
                    "auto: free unless the scene or --set gives insertion.release, drop_height or gap"),
    },
    "contact": {
        "model": ("hooke/stiffness", "choice:hooke/stiffness|hooke", None,
                  "hooke/stiffness: the paper's linear law (kn from E and radii); hooke: LIGGGHTS' material-based model"),
    },
    "insertion": {
        "batch_percent": (2.0, "float", _pct, "spheres per batch, percent of N"),
        "interval_steps": (5000, "int", _within(1, 1e9), "steps between batches"),
        "interval_s": (None, "float", _pos, "instead of interval_steps: time between batches, s"),
        "drop_height": (4.0, "float", _within(1e-6, 1e4), "height of the insertion region's bottom above the floor, m"),
        "seed": (1, "int", _nonneg, "random seed (insertion positions and size choice)"),
        "volume_fraction": (0.15, "float", _pos, "solid fraction of a batch inside the insertion region"),
        "release": ("fixed", "choice:fixed|above_bed", None,
                    "fixed (the paper's): every batch from the region at drop_height; above_bed: each batch from "
                    "insertion.gap above the bed's top at that moment, so falls stay short (a departure from the "
                    "paper, for wide gradings; docs/physics.md, Insertion)"),
        "gap": (None, "float", _within(0.0, 1e4),
                "with release = above_bed: height of the batch region's bottom above the bed's top, m "
                "(default: one largest diameter)"),
        "impact_limit": (0.6, "float", _within(1e-3, 10.0),
                         "refuse a scene whose worst head-on coarse-on-fine impact overlaps the fine sphere by more "
                         "than this fraction of its radius (docs/physics.md, Impact check)"),
    },
    "time": {
        "dt": (None, "float", _pos, "time step, s (default: dt_fraction x the critical step)"),
        "dt_fraction": (0.1, "float", _fraction_dt, "time step as a fraction of the critical step (docs/accuracy.md)"),
        "force": (False, "bool", None, "accept a time step above the safe bound"),
    },
    "stop": {
        "stability_ratio": (0.01, "float", _pos, "stop when S_c (Eq. 10) is at most this"),
        "check_every": (1000, "int", _within(1, 1e9), "evaluate S_c every this many steps once all batches are in"),
        "max_steps": (3_000_000, "int", _within(1, 1e10), "give up (run reported not stable) after this many steps"),
        "definition": ("mean", "choice:mean|sum", None, "S_c as YADE's ratio of means, or Eq. 10's ratio of sums"),
        "min_contacts_per_sphere": (1.0, "float", _nonneg,
                                    "also require at least this many contacts (pairs and walls) per sphere, so a "
                                    "bouncing gas with one momentary contact is never called stable"),
        "all_in_contact": (False, "bool", None,
                           "also wait until every sphere touches a sphere or a wall: none left in flight (the "
                           "mean-based S_c lets a few light spheres bounce)"),
    },
    "consolidation": {
        "mode": ("off", "choice:off|oedometric|isotropic", None,
                 "after the deposition's own stop, bring the specimen to stresses: oedometric (no lateral strain, a "
                 "lid servo-controlled to the vertical stress, gravity kept) or isotropic (all three principal "
                 "stresses servo-controlled; gravity off unless consolidation.gravity); off (default): the deck "
                 "ends at the deposited specimen, as without this section (docs/consolidation.md)"),
        "stresses": (None, "list", None,
                     "the levels, Pa, in order (the lid's vertical stress, or the mean stress of isotropic "
                     "consolidation); a level below the one before it is an unloading step"),
        "tolerance": (0.01, "float", _within(1e-4, 0.2),
                      "a level is reached when the boundary stress is within this fraction of it (and S_c is "
                      "under stop.stability_ratio), both held over consolidation.window checks"),
        "inertial_number": (1e-3, "float", _within(1e-6, 1.0),
                            "loading rate as the inertial number I = strain rate x d_mean x sqrt(density / stress): "
                            "the boundaries move at most this fast (quasi-static at I <= 1e-3)"),
        "strain_rate": (None, "float", _within(1e-6, 1e3),
                        "instead of inertial_number: the boundaries' largest strain rate, 1/s (warned above I 1e-3)"),
        "gravity": (None, "bool", None,
                    "keep gravity while consolidating (default: true for oedometric, false for isotropic)"),
        "window": (3, "int", _within(1, 100), "checks in a row a level's conditions must hold"),
        "check_every": (500, "int", _within(1, 1e9), "steps between a level's checks"),
        "max_steps": (400_000, "int", _within(1, 1e10),
                      "a level still unreached after this many steps is recorded as not stable and the next one begins"),
    },
    "output": {
        "thermo_every": (1000, "int", _within(1, 1e9), "steps between lines of the S_c and energy history"),
        "vtk": (False, "bool", None, "also write LIGGGHTS' VTK dump of the final specimen"),
        "checkpoint_minutes": (10.0, "float", _within(0.0, 1e6),
                               "write a restart checkpoint (checkpoint-STEP.restart, the last two kept) after the first "
                               "batch, landing or S_c check this many minutes of wall time after the last, so that "
                               "`sievepack run --resume RUN_DIR` continues a stopped run from it; 0: none. LAMMPS only "
                               "(LIGGGHTS 3.8 has no wall-clock variable; its runs write none) (docs/command-line.md, "
                               "Checkpoints and resume)"),
        "peak_overlap": (False, "bool", None,
                         "record every step's largest sphere-wall overlap over the sphere's radius (peak_overlap.txt, "
                         "metrics impact.measured_peak_wall); costs a per-sphere pass per step"),
    },
}

SAFE_DT_FRACTION = 0.2


@dataclass(frozen=True)
class Scene:
    """A validated scene: ``values[section][key]``, plus where it came from."""

    values: dict
    source: str
    base_dir: Path
    given: frozenset = frozenset()  # "section.key" of every value the file or a --set gave, not a default

    def __getitem__(self, section: str) -> dict:
        return self.values[section]

    @property
    def name(self) -> str:
        return self.values["scene"]["name"]


def defaults() -> dict:
    return {sec: {k: copy.deepcopy(spec[0]) for k, spec in keys.items()} for sec, keys in SCHEMA.items()}


def _parse_override(text: str) -> tuple[str, str, Any]:
    m = re.match(r"^([a-z_]+)\.([a-z_]+)=(.*)$", text.strip())
    if not m:
        raise SievepackError(f"--set {text!r}: expected SECTION.KEY=VALUE, e.g. --set insertion.batch_percent=5")
    section, key, raw = m.groups()
    try:
        value = tomllib.loads(f"v = {raw}")["v"]
    except tomllib.TOMLDecodeError:
        value = raw  # a bare word such as periodic or hooke
    return section, key, value


def _check_value(where: str, value: Any, kind: str, check) -> Any:
    if value is None:
        return None
    if kind == "float":
        if isinstance(value, bool) or not isinstance(value, (int, float)):
            raise SievepackError(f"{where}: expected a number in SI units, got {value!r}")
        value = float(value)
        if not math.isfinite(value):
            raise SievepackError(f"{where}: must be finite, got {value!r}")
    elif kind == "int":
        if isinstance(value, bool) or not isinstance(value, int):
            if isinstance(value, float) and value.is_integer():
                value = int(value)
            else:
                raise SievepackError(f"{where}: expected a whole number, got {value!r}")
    elif kind == "bool":
        if not isinstance(value, bool):
            raise SievepackError(f"{where}: expected true or false, got {value!r}")
    elif kind in ("str", "path"):
        if not isinstance(value, str):
            raise SievepackError(f"{where}: expected a string, got {value!r}")
    elif kind.startswith("choice:"):
        options = kind.split(":", 1)[1].split("|")
        if value not in options:
            raise SievepackError(f"{where}: must be one of {', '.join(options)}, got {value!r}")
    elif kind == "list":
        if not isinstance(value, list) or not all(isinstance(x, (int, float)) and not isinstance(x, bool) for x in value):
            raise SievepackError(f"{where}: expected a list of numbers, got {value!r}")
        value = [float(x) for x in value]
    elif kind == "rows":
        if not isinstance(value, list):
            raise SievepackError(f"{where}: expected a list of rows, got {value!r}")
    if check is not None:
        problem = check(value)
        if problem:
            raise SievepackError(f"{where}: {problem}, got {value!r}")
    return value


def read_toml(path: Path, what: str) -> dict:
    """A TOML file as a dict; a missing or malformed file is a one-line error naming it."""
    try:
        return tomllib.loads(path.read_text())
    except FileNotFoundError:
        raise SievepackError(f"{path}: no such {what} file") from None
    except IsADirectoryError:
        raise SievepackError(f"{path}: a directory, not a {what} file (a {what} is a TOML file)") from None
    except UnicodeDecodeError:
        raise SievepackError(f"{path}: not a text file (a {what} is a TOML file)") from None
    except OSError as exc:
        raise SievepackError(f"{path}: cannot read the {what} file ({exc.strerror or exc})") from None
    except tomllib.TOMLDecodeError as exc:
        raise SievepackError(f"{path}: not valid TOML ({exc})") from None


PRESETS = Path(__file__).resolve().parent / "presets.toml"


def preset_overrides(name: str | None) -> list[str]:
    """The --set overrides of a named preset (sievepack/presets.toml); none for no preset."""
    if name is None:
        return []
    presets = read_toml(PRESETS, "presets")
    if name not in presets:
        raise SievepackError(f"--preset {name}: no such preset (one of: {', '.join(sorted(presets))})")
    return list(presets[name]["set"])


def load_scene(path: str | Path | None = None, overrides: list[str] | None = None) -> Scene:
    """Read a scene file (or the built-in base case when ``path`` is None), apply ``--set`` overrides, validate."""
    if path is None:
        raw, source, base_dir = {}, "built-in base case", REPO
    else:
        p = Path(path)
        if not p.exists():
            p = ready_scene(str(path)) or p
        if not p.exists():
            ready = ", ".join(sorted(f.stem for f in READY_SCENES.glob("*.toml") if not f.stem.startswith("_")))
            raise SievepackError(f"{path}: no such scene file, nor a ready scene of that name ({ready})")
        raw = read_toml(p, "scene")
        source, base_dir = str(p), p.resolve().parent
    values, given = defaults(), set()
    for section, keys in raw.items():
        if section not in SCHEMA:
            raise SievepackError(f"{source}: unknown section [{section}] (known: {', '.join(SCHEMA)})")
        if not isinstance(keys, dict):
            raise SievepackError(f"{source}: [{section}] must be a table of keys")
        for key, value in keys.items():
            values[section][key] = _checked(source, section, key, value)
            given.add(f"{section}.{key}")
    for text in overrides or []:
        section, key, value = _parse_override(text)
        if section not in SCHEMA:
            raise SievepackError(f"--set {text}: unknown section [{section}] (known: {', '.join(SCHEMA)})")
        values[section][key] = _checked(f"--set {text}", section, key, value)
        given.add(f"{section}.{key}")
    if values["material"]["rolling_damping"] is None:
        values["material"]["rolling_damping"] = default_rolling_damping(values["time"])
    scene = Scene(values, source, base_dir, frozenset(given))
    _check_combinations(scene)
    return scene


# LAMMPS' rolling dashpot is integrated explicitly: measured (docs/physics.md, Rolling resistance), a bed
# with one settles at up to 0.15 of the critical step and chatters without end at 0.2
ROLLING_DASHPOT_DT_FRACTION = 0.15
ROLLING_DAMPING = 0.5  # of critical, where the step allows one


def default_rolling_damping(time_: dict) -> float:
    """The rolling dashpot a scene gets unless it gives one: half critical where the step (as a fraction of the
    critical one) is small enough for it, none where it is not or is not known before the plan (time.dt given)."""
    small = time_["dt"] is None and time_["dt_fraction"] <= ROLLING_DASHPOT_DT_FRACTION
    return ROLLING_DAMPING if small else 0.0


def _checked(source: str, section: str, key: str, value: Any) -> Any:
    spec = SCHEMA[section].get(key)
    if spec is None:
        raise SievepackError(f"{source}: unknown key {section}.{key} (known in [{section}]: {', '.join(SCHEMA[section])})")
    return _check_value(f"{source}: {section}.{key}", value, spec[1], spec[2])


def _check_combinations(scene: Scene) -> None:
    g, src = scene["gsd"], scene.source
    given = [k for k in ("table", "rows", "radius", "mix_radii") if g[k] is not None]
    if len(given) > 1:
        raise SievepackError(f"{src}: gsd.{given[0]} and gsd.{given[1]} both given; a scene has one size distribution")
    if (g["mix_radii"] is None) != (g["mix_number_fractions"] is None):
        raise SievepackError(f"{src}: gsd.mix_radii and gsd.mix_number_fractions go together")
    if g["mix_radii"] is not None:
        r, f = g["mix_radii"], g["mix_number_fractions"]
        if len(r) != len(f) or len(r) < 2:
            raise SievepackError(f"{src}: gsd.mix_radii and gsd.mix_number_fractions need the same length, at least 2")
        if any(x <= 0 for x in r):
            raise SievepackError(f"{src}: gsd.mix_radii: radii must be > 0, got {r}")
        if any(x < 0 for x in f) or not math.isclose(sum(f), 1.0, abs_tol=1e-9):
            raise SievepackError(f"{src}: gsd.mix_number_fractions: must be >= 0 and sum to 1, got {f}")
        if len(set(r)) != len(r):
            raise SievepackError(f"{src}: gsd.mix_radii: radii must differ, got {r}")
    if g["classes"] is not None and g["table"] is None and g["rows"] is None:
        raise SievepackError(f"{src}: gsd.classes applies to a sieve table (gsd.table or gsd.rows)")
    if scene["insertion"]["interval_s"] is not None and scene["insertion"]["interval_steps"] != SCHEMA["insertion"]["interval_steps"][0]:
        raise SievepackError(f"{src}: insertion.interval_steps and insertion.interval_s both given; use one")
    m = scene["material"]
    if (m["e_min"] is None) != (m["e_max"] is None) or (m["e_min"] is not None and m["e_min"] >= m["e_max"]):
        raise SievepackError(f"{src}: material.e_min and material.e_max go together, with e_min < e_max "
                             f"(got {m['e_min']} and {m['e_max']})")
    if scene["insertion"]["gap"] is not None and scene["insertion"]["release"] != "above_bed":
        raise SievepackError(f"{src}: insertion.gap applies to insertion.release = 'above_bed' (the fixed release "
                             f"starts at insertion.drop_height)")
    if m["rolling_friction"] > 0 and m["friction_deg"] == 0 and not m["deposition_friction_deg"]:
        raise SievepackError(f"{src}: material.rolling_friction = {m['rolling_friction']:g} with material.friction_deg = 0: "
                             f"with frictionless sliding nothing sets a sphere rolling, so rolling resistance would do "
                             f"nothing; give material.friction_deg > 0 or drop material.rolling_friction")
    if scene["engine"]["name"] == "liggghts":
        lammps_only = [k for k in ("rolling_stiffness", "rolling_damping") if f"material.{k}" in scene.given]
        if lammps_only:
            raise SievepackError(f"{src}: material.{lammps_only[0]} sets LAMMPS' rolling spring-dashpot; LIGGGHTS' "
                                 f"rolling_friction epsd2 derives its own stiffness (2.25 mu_r^2 R_eff^2 kn) and has no "
                                 f"dashpot: drop it, or use engine.name = 'lammps'")
    t = scene["target"]
    aims = [k for k in ("porosity", "void_ratio", "relative_density") if t[k] is not None]
    if len(aims) > 1:
        raise SievepackError(f"{src}: target.{aims[0]} and target.{aims[1]} both given; a specimen has one target")
    if scene["time"]["dt"] is not None and scene["time"]["dt_fraction"] != SCHEMA["time"]["dt_fraction"][0]:
        raise SievepackError(f"{src}: time.dt and time.dt_fraction both given; use one")
    _check_consolidation(scene)


def _check_consolidation(scene: Scene) -> None:
    """The [consolidation] section's rules that one key's check cannot see."""
    c, src = scene["consolidation"], scene.source
    # a key given at its default says nothing (a resolved scene gives every key)
    given = sorted(k for k in scene.given if k.startswith("consolidation.") and k != "consolidation.mode"
                   and c[k.split(".", 1)[1]] != SCHEMA["consolidation"][k.split(".", 1)[1]][0])
    if c["mode"] == "off":
        if given:
            raise SievepackError(f"{src}: {given[0]} with consolidation.mode = 'off': set consolidation.mode to "
                                 f"'oedometric' or 'isotropic', or drop it")
        return
    if not c["stresses"]:
        raise SievepackError(f"{src}: consolidation.stresses: consolidation.mode = '{c['mode']}' needs the levels, "
                             f"Pa, e.g. stresses = [50e3, 100e3, 200e3]")
    bad = [s for s in c["stresses"] if not (1.0 <= s <= 1e9)]
    if bad:
        raise SievepackError(f"{src}: consolidation.stresses: every level must be within 1..1e9 Pa, got {bad[0]!r}")
    if len(c["stresses"]) > 40:
        raise SievepackError(f"{src}: consolidation.stresses: at most 40 levels, got {len(c['stresses'])}")
    if "consolidation.strain_rate" in scene.given and "consolidation.inertial_number" in scene.given:
        raise SievepackError(f"{src}: consolidation.strain_rate and consolidation.inertial_number both given; use one")
    if scene["engine"]["name"] != "lammps":
        raise SievepackError(f"{src}: [consolidation] runs on LAMMPS only (its servo, fix controller, and its moving "
                             f"region walls); LIGGGHTS 3.8's servo wall was not measured against it: set "
                             f"engine.name = 'lammps'")


def resolve_path(scene: Scene, value: str) -> Path:
    """A path from the scene, relative to the scene file's folder."""
    p = Path(value)
    return p if p.is_absolute() else scene.base_dir / p

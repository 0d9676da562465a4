"""Where the small periodic cells of a grading keep their runs: runs/calibration/ (`[target]`) and
runs/limits/ (`sievepack limits`), one folder per grading and material, named by a digest of them,
so that any later scene of the same soil finds them."""
from __future__ import annotations

import hashlib
import json
import os
from pathlib import Path

from sievepack.scene import Scene, resolve_path, shown, work_dir

# the material keys a cell's result does not depend on: the control the cells set, and the lab's limits
NOT_THE_SOIL = ("deposition_friction_deg", "e_min", "e_max")


def soil_digest(scene: Scene) -> str:
    """A digest of the scene's grading (a sieve table by its contents, wherever it lies) and material
    (NOT_THE_SOIL aside, and the rolling dashpot where it is the step's default)."""
    gsd = dict(scene["gsd"])
    if gsd.get("table"):
        table = resolve_path(scene, gsd["table"])
        gsd["table"] = hashlib.sha256(table.read_bytes()).hexdigest() if table.is_file() else str(table)
    # the rolling dashpot follows the time step unless the scene gives it, and limits are kept across steps
    material = {k: v for k, v in scene["material"].items() if k not in NOT_THE_SOIL
                and not (k == "rolling_damping" and "material.rolling_damping" not in scene.given)}
    return hashlib.sha256(json.dumps({"gsd": gsd, "material": material}, sort_keys=True,
                                     default=str).encode()).hexdigest()[:10]


def write_atomically(path: Path, text: str) -> None:
    """Write aside, then rename: a process reading the cache meanwhile sees the old file or the new, never half."""
    tmp = path.with_name(f".{path.name}.{os.getpid()}.tmp")
    tmp.write_text(text)
    tmp.replace(path)


def limits_file(scene: Scene) -> Path:
    """runs/limits/DIGEST/limits.json: the DEM density limits of this scene's soil, once measured."""
    return work_dir() / "runs" / "limits" / soil_digest(scene) / "limits.json"


def known_limits(scene: Scene) -> dict | None:
    """e_min and e_max that `sievepack limits` measured for this scene's soil, or None."""
    f = limits_file(scene)
    try:
        data = json.loads(f.read_text()) if f.exists() else None
    except ValueError:
        return None
    if not data or "e_min" not in data:
        return None
    return {"e_min": data["e_min"], "e_max": data["e_max"],
            "source": shown(f)}


def lab_match_file(scene):
    """runs/limits/DIGEST/lab-match.json: the rolling resistance that makes this soil's loosest packing the
    laboratory's e_max, where later runs of the soil with those laboratory limits find it (calibrated_rolling)."""
    return limits_file(scene).parent / "lab-match.json"


def calibrated_rolling(scene) -> dict | None:
    """The lab-matched mu_r of this scene's soil (lab_match_file) when the scene gives the same laboratory
    limits and no rolling resistance of its own, else None."""
    m = scene["material"]
    if m["e_min"] is None or "material.rolling_friction" in scene.given:
        return None
    f = lab_match_file(scene)
    try:
        data = json.loads(f.read_text())
    except (OSError, ValueError):
        return None
    if (data.get("lab") or {}) != {"e_min": m["e_min"], "e_max": m["e_max"]}:
        return None
    return {**data, "source": shown(f)}

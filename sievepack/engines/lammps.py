"""LAMMPS from PyPI (`pip install 'lammps[mpi]'`, in sievepack's venv): its `lmp` and the MPICH
`mpirun` it brings sit in the venv's bin/, its MPI library (libmpi.so.12) in the venv's lib/,
which must be on LD_LIBRARY_PATH. Deck: templates/lammps/deposit.lmp.j2 (GRANULAR package)."""
from __future__ import annotations

import os
import shutil
from contextlib import contextmanager
from importlib.metadata import PackageNotFoundError, version

from sievepack.engines import base
from sievepack.engines.base import Engine
from sievepack.errors import SievepackError


class Lammps(Engine):
    name = "lammps"
    title = "LAMMPS"
    log = "log.lammps"
    executable_name = "lmp"
    template = "lammps/deposit.lmp.j2"
    sc_pair_force = "pair_style"
    class_groups = True  # a LAMMPS wall has one stiffness, and the linear law's kn = E r differs per class
    checkpoints = True  # variable timer, is_file() and write_restart between runs
    multi_neighbor = True  # LAMMPS since 2021: Shire, Hanley and Stratford's polydisperse neighbour lists

    def executable(self) -> str:
        exe = base.VENV_BIN / "lmp"
        if exe.exists():
            return str(exe)
        found = shutil.which("lmp")
        if not found:
            raise SievepackError("LAMMPS' 'lmp' is not installed; run `make setup` (PyPI package lammps[mpi])")
        return found

    @contextmanager
    def session(self):
        env = dict(os.environ)
        if (base.VENV_LIB / "libmpi.so.12").exists():
            env["LD_LIBRARY_PATH"] = os.pathsep.join(p for p in (str(base.VENV_LIB), env.get("LD_LIBRARY_PATH")) if p)
        yield env

    def solver_paths(self) -> dict[str, str]:
        if not (base.VENV_BIN / "lmp").exists():
            return {}
        return {"PATH": str(base.VENV_BIN), "LD_LIBRARY_PATH": str(base.VENV_LIB)}

    def mpirun(self) -> list[str]:
        mpirun = base.VENV_BIN / "mpirun"  # the wheel's lmp is linked to the MPICH it brings
        return [str(mpirun) if mpirun.exists() else "mpirun"]

    def cluster_launcher(self, np_ranks: int) -> list[str]:
        # the wheel's lmp is linked to MPICH, which Slurm starts through PMI-2; srun's default
        # (MpiDefault=none on many clusters) would start np copies of a one-process run instead
        return ["srun", "--mpi=pmi2", "-n", str(np_ranks)]

    def version(self) -> str:
        try:
            return f"LAMMPS {version('lammps')} (PyPI lammps)"
        except PackageNotFoundError:
            return "LAMMPS (unknown version)"

    def deck_context(self, scene, tables, mu_deposit=None, rolling=None) -> dict:
        """pair_coeff and wall coefficients of the linear law for LAMMPS' granular styles; checks what LAMMPS cannot do.

        LAMMPS multiplies the hooke damping coefficient by m_eff (damping mass_velocity), as LIGGGHTS
        does gamman, so gamma_n carries over unchanged; its tangential dashpot is x_gamma gamma_n,
        so x_gamma = gammat/gamman.
        """
        src = scene.source
        if scene["contact"]["model"] != "hooke/stiffness":
            raise SievepackError(f"{src}: contact.model = {scene['contact']['model']!r} is LIGGGHTS' material-based "
                                 f"Hooke law; with engine.name = 'lammps' use contact.model = 'hooke/stiffness' (the paper's law)")
        if scene["output"]["vtk"]:
            raise SievepackError(f"{src}: output.vtk asks for LIGGGHTS' VTK dump, which the LAMMPS wheel lacks; "
                                 f"drop it (paraview.vtk is written for every run of either engine)")
        k = tables.kn.shape[0] - 1

        mu = tables.mu if mu_deposit is None else mu_deposit

        def coeffs(i, j):
            x = tables.gammat[i, j] / tables.gamman[i, j] if tables.gamman[i, j] > 0 else 0.0
            roll = "" if rolling is None else (f" rolling sds {rolling.k_roll[i, j]:.10g} {rolling.gamma_roll[i, j]:.10g} "
                                               f"{rolling.mu_roll[i, j]:.10g}")
            return {"kn": f"{tables.kn[i, j]:.10g}", "gn": f"{tables.gamman[i, j]:.10g}", "kt": f"{tables.kt[i, j]:.10g}",
                    "gt": f"{tables.gammat[i, j]:.10g}", "roll": roll,
                    "xg": f"{x:.10g}", "mu": f"{mu[i, j]:.10g}", "mu_restore": f"{tables.mu[i, j]:.10g}"}

        pairs = [{"i": i + 1, "j": j + 1, **coeffs(i, j)} for i in range(k) for j in range(i, k)]
        walls = [{"type": i + 1, **coeffs(i, k)} for i in range(k)]
        return {"pairs": pairs, "walls": walls, "pair_style": pair_style_for(scene, pairs, rolling is not None)}


# Laws pair_style gran/hooke/history carries: one kn, kt, gamma_n, gamma_t and mu for every pair.
# It computes the same linear spring-dashpot with Coulomb-capped tangential history as pair granular's
# hooke + linear_history + damping mass_velocity, at 0.4 of its cost in Pair (docs/bench.md, "Pair styles").
ONE_LAW_KEYS = ("kn", "gn", "kt", "gt", "mu", "mu_restore")


def pair_style_for(scene, pairs: list[dict], rolling: bool = False) -> str:
    """The cheapest LAMMPS pair style that carries the scene's law: ``gran/hooke/history`` when every
    sphere pair has the same coefficients (a one-class bed, or classes the law gives one stiffness)
    and no rolling resistance, else ``granular``, whose pair_coeff is per class pair (kn = 2 E ri rj/(ri + rj)
    differs) and which alone has a rolling model."""
    if scene["engine"].get("pair_style", "auto") == "granular" or rolling:
        return "granular"
    one = all(all(p[key] == pairs[0][key] for key in ONE_LAW_KEYS) for p in pairs)
    return "gran/hooke/history" if one else "granular"

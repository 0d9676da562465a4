"""The two solvers sievepack can drive: where each lives, how it is launched, what it is called.

* ``liggghts``: LIGGGHTS 3.8 from Debian (``liggghts`` on PATH); ``--np`` uses the system's
  mpirun (OpenMPI, which needs ``--allow-run-as-root`` as root).
* ``lammps``: LAMMPS from PyPI (``pip install 'lammps[mpi]'``, in sievepack's venv): its
  ``lmp`` and the MPICH ``mpirun`` it brings sit in the venv's bin/, and its MPI library
  (libmpi.so.12) in the venv's lib/, which must be on LD_LIBRARY_PATH.
"""
from __future__ import annotations

import os
import shutil
import subprocess
import sys
from dataclasses import dataclass
from pathlib import Path

from sievepack.errors import SievepackError

VENV_BIN = Path(sys.prefix) / "bin"
VENV_LIB = Path(sys.prefix) / "lib"


@dataclass(frozen=True)
class Engine:
    name: str
    log: str  # the solver's own log file in the run directory

    def executable(self) -> str:
        if self.name == "liggghts":
            exe = shutil.which("liggghts")
            if not exe:
                raise SievepackError("'liggghts' is not on PATH; install it with `make setup` (Debian package liggghts)")
            return exe
        exe = VENV_BIN / "lmp"
        if not exe.exists():
            found = shutil.which("lmp")
            if not found:
                raise SievepackError("LAMMPS' 'lmp' is not installed; run `make setup` (PyPI package lammps[mpi])")
            return found
        return str(exe)

    def env(self) -> dict:
        env = dict(os.environ)
        if self.name == "lammps" and (VENV_LIB / "libmpi.so.12").exists():
            env["LD_LIBRARY_PATH"] = os.pathsep.join(p for p in (str(VENV_LIB), env.get("LD_LIBRARY_PATH")) if p)
        return env

    def launcher(self, np_ranks: int) -> list[str]:
        if np_ranks <= 1:
            return []
        if self.name == "lammps":  # the wheel's lmp is linked to the MPICH it brings, so use its mpirun
            mpirun = VENV_BIN / "mpirun"
            return [str(mpirun) if mpirun.exists() else "mpirun", "-np", str(np_ranks)]
        cmd = ["mpirun", "-np", str(np_ranks)]
        if hasattr(os, "geteuid") and os.geteuid() == 0:
            cmd.insert(1, "--allow-run-as-root")  # OpenMPI refuses root without it
        return cmd

    def command(self, np_ranks: int, launcher: str | None = None) -> list[str]:
        import shlex

        if launcher:
            try:
                prefix = shlex.split(launcher.format(np=np_ranks))
            except (KeyError, IndexError, ValueError) as exc:
                raise SievepackError(f"--launcher {launcher!r}: {{np}} is the only placeholder it may hold "
                                     f"(the rank count), e.g. 'srun -n {{np}}' ({type(exc).__name__}: {exc})") from None
        else:
            prefix = self.launcher(np_ranks)
        return prefix + [self.executable(), "-in", "in.deposit", "-log", self.log, "-echo", "none"]

    def version(self) -> str:
        if self.name == "lammps":
            from importlib.metadata import PackageNotFoundError, version
            try:
                return f"LAMMPS {version('lammps')} (PyPI lammps)"
            except PackageNotFoundError:
                return "LAMMPS (unknown version)"
        exe = shutil.which("liggghts")
        if not exe:
            return "missing"
        try:
            out = subprocess.run(["dpkg-query", "-W", "-f=${Version}", "liggghts"], capture_output=True, text=True,
                                 timeout=10)
            if out.returncode == 0 and out.stdout:
                return f"LIGGGHTS {out.stdout.strip()} (Debian)"
        except (OSError, subprocess.SubprocessError):
            pass
        return exe


ENGINES = {"liggghts": Engine("liggghts", "log.liggghts"), "lammps": Engine("lammps", "log.lammps")}

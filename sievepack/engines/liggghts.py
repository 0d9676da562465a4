"""LIGGGHTS 3.8 from Debian (`liggghts` on PATH); --np uses the system's mpirun (OpenMPI, which
needs --allow-run-as-root as root). Deck: templates/liggghts/deposit.lmp.j2."""
from __future__ import annotations

import os
import shutil
import subprocess
import tempfile
from contextlib import contextmanager

from sievepack.engines.base import Engine
from sievepack.errors import SievepackError


class Liggghts(Engine):
    name = "liggghts"
    title = "LIGGGHTS"
    log = "log.liggghts"
    executable_name = "liggghts"
    template = "liggghts/deposit.lmp.j2"

    def executable(self) -> str:
        exe = shutil.which("liggghts")
        if not exe:
            raise SievepackError("'liggghts' is not on PATH; install it with `make setup` (Debian package liggghts)")
        return exe

    @staticmethod
    def openmpi_mpirun() -> str:
        # Debian's LIGGGHTS is linked to OpenMPI; the venv's bin/ (first on PATH when activated, and in
        # sievepack's Slurm scripts) holds MPICH's mpirun, which cannot start it
        return "mpirun.openmpi" if shutil.which("mpirun.openmpi") else "mpirun"

    @contextmanager
    def session(self):
        # a one-rank LIGGGHTS is an OpenMPI singleton, which by default starts a daemon of its own; two
        # started at once on a loaded machine can fail MPI_Init ("Unable to start a daemon on the local
        # node", seen with calibration cells run side by side), and a singleton never spawns, so it needs none.
        # Every OpenMPI job of one user also keeps its session files under one /tmp/ompi.<host>.<uid>, where
        # a run that ends removes directories a run starting beside it is creating (MPI_Init failed on
        # "/tmp/ompi.vm.0/jf.0/1" with a study running beside the suite), so each run gets its own. The path
        # stays short: OpenMPI puts Unix sockets there, whose paths are limited to 108 bytes.
        tmp = tempfile.mkdtemp(prefix="spk-ompi-", dir="/tmp" if os.path.isdir("/tmp") else None)
        try:
            yield dict(os.environ, OMPI_MCA_ess_singleton_isolated="1", OMPI_MCA_orte_tmpdir_base=tmp)
        finally:
            shutil.rmtree(tmp, ignore_errors=True)

    def mpirun(self) -> list[str]:
        if hasattr(os, "geteuid") and os.geteuid() == 0:
            return [self.openmpi_mpirun(), "--allow-run-as-root"]  # OpenMPI refuses root without it
        return [self.openmpi_mpirun()]

    def cluster_launcher(self, np_ranks: int) -> list[str]:
        # Debian's LIGGGHTS is linked to OpenMPI: its mpirun starts the ranks inside the job's
        # allocation (srun --mpi=pmi2 fails for it, and Debian's Slurm lacks PMIx for OpenMPI)
        return [self.openmpi_mpirun(), "-np", str(np_ranks)]

    def version(self) -> str:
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

"""What every solver sievepack drives must say about itself: one class, one module per engine.

An engine is its executable and how it is launched under MPI, its log file, its deck template
(which extends templates/common/base.lmp.j2), the engine-specific part of the deck's context and
what it cannot do (raised as SievepackError naming the scene key), the layout of its contact dump,
and how its deck measures the normal force of a sphere pair for S_c (postproc reads that from the
plan, never from the engine's name). Adding an engine is a module here and its template
(docs/engines.md, Adding an engine).
"""
from __future__ import annotations

import os
from contextlib import contextmanager
import shlex
import sys
from pathlib import Path

from sievepack.errors import SievepackError

VENV_BIN = Path(sys.prefix) / "bin"
VENV_LIB = Path(sys.prefix) / "lib"


class Engine:
    name: str = ""              # engine.name in a scene
    title: str = ""             # how reports name it
    log: str = ""               # the solver's own log file in the run directory
    executable_name: str = ""   # what a cluster's PATH has it as (the Slurm script runs this)
    template: str = ""          # the deck template, under templates/
    # how the deck sums the normal force of sphere pairs for S_c: "pair_style" (the pair style's own
    # normal force, spring and dashpot), else decided by the contact law (postproc.analyze)
    sc_pair_force: str = "contact_law"
    # each batch file also adds its spheres to a group per size class (the deck's walls are per class)
    class_groups: bool = False
    # has size-aware neighbour lists (`neighbor multi` with `comm_modify mode multi`), used on graded beds
    multi_neighbor: bool = False
    # can write timed checkpoints between runs (a wall-clock `variable ... timer` and `is_file()`), so a stopped
    # run resumes (`sievepack run --resume`)
    checkpoints: bool = False

    def executable(self) -> str:
        raise NotImplementedError

    @contextmanager
    def session(self):
        """The environment one solver run starts in, for as long as the run lasts."""
        yield dict(os.environ)

    def solver_paths(self) -> dict[str, str]:
        """Directories a batch script puts first on PATH and LD_LIBRARY_PATH so that the solver
        sievepack installed is the one a job runs (none: the cluster's own, from its PATH)."""
        return {}

    def mpirun(self) -> list[str]:
        return ["mpirun"]

    def cluster_launcher(self, np_ranks: int) -> list[str]:
        """How a Slurm task starts the solver on np_ranks processes, right for the solver's MPI."""
        return ["srun", "-n", str(np_ranks)]

    def launcher(self, np_ranks: int) -> list[str]:
        return [] if np_ranks <= 1 else self.mpirun() + ["-np", str(np_ranks)]

    def command(self, np_ranks: int, launcher: str | None = None, deck: str = "in.deposit",
                log: str | None = None) -> list[str]:
        if launcher:
            try:
                prefix = shlex.split(launcher.format(np=np_ranks))
            except (KeyError, IndexError, ValueError) as exc:
                raise SievepackError(f"--launcher {launcher!r}: {{np}} is the only placeholder it may hold "
                                     f"(the rank count), e.g. 'srun -n {{np}}' ({type(exc).__name__}: {exc})") from None
        else:
            prefix = self.launcher(np_ranks)
        return prefix + [self.executable(), "-in", deck, "-log", log or self.log, "-echo", "none"]

    def version(self) -> str:
        raise NotImplementedError

    def deck_context(self, scene, tables, mu_deposit=None, rolling=None) -> dict | None:
        """The engine's own part of the deck context (plan["engine_context"]); raises on what it cannot do.
        ``mu_deposit``: the friction table while depositing, when it is not tables.mu (restored after);
        ``rolling``: physics.RollingTables when the scene has rolling resistance."""
        return None

"""The LAMMPS python module, loaded in-process (for the Voronoi tessellation).

The PyPI wheel (``lammps[mpi]``) links LAMMPS to the MPICH it brings, whose libmpi.so.12
lives in the virtualenv's lib/. LD_LIBRARY_PATH set inside a running process no longer
reaches the loader, so the library is loaded by path before the module is imported.
"""
from __future__ import annotations

import ctypes
import sys
from pathlib import Path

from postproc.errors import PostprocError

VENV_LIB = Path(sys.prefix) / "lib"


def import_lammps():
    lib = VENV_LIB / "libmpi.so.12"
    if lib.exists():
        ctypes.CDLL(str(lib), mode=ctypes.RTLD_GLOBAL)
    try:
        import lammps
    except (ImportError, OSError) as exc:
        raise PostprocError(f"cannot import the LAMMPS python module ({exc}); run `make setup`") from None
    return lammps

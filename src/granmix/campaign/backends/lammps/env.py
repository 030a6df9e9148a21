"""Make the PyPI ``lammps`` wheel importable and find the ``mpiexec`` of the ``mpich`` wheel.

The ``mpich`` wheel puts ``libmpi.so.12`` in ``<venv>/lib``, which is not on the loader's path;
``liblammps.so`` needs it. :func:`preload_mpi` loads it once with ``RTLD_GLOBAL`` (ctypes) so that
``import lammps`` works without ``LD_LIBRARY_PATH``; call it before the first ``import lammps``.
Ranks: ``<venv>/bin/mpiexec -n R <venv>/bin/python -m ...`` starts R ranks, each creating
``lammps.lammps()`` on MPI_COMM_WORLD (no mpi4py needed).
"""

from __future__ import annotations

import ctypes
import os
import sys
from functools import cache
from pathlib import Path

_MPI_LIB = "libmpi.so.12"


def _prefix_dirs() -> list[Path]:
    """Folders that may hold the mpich wheel's lib/ and bin/ (the venv first)."""
    dirs = [Path(sys.prefix), Path(sys.base_prefix)]
    return [d for i, d in enumerate(dirs) if d not in dirs[:i]]


@cache
def preload_mpi() -> str | None:
    """Load ``libmpi.so.12`` globally; returns its path, or None when it is not found."""
    for prefix in _prefix_dirs():
        lib = prefix / "lib" / _MPI_LIB
        if lib.exists():
            ctypes.CDLL(os.fspath(lib), mode=ctypes.RTLD_GLOBAL)
            return os.fspath(lib)
    return None


@cache
def lammps_status() -> tuple[bool, str]:
    """(True, "LAMMPS <version>") when ``lammps`` imports and has the GRANULAR package, else
    (False, the reason and the fix)."""
    preload_mpi()
    try:
        import lammps
    except ImportError as exc:
        return False, f"lammps is not importable ({exc}); pip install 'granmix[lammps]'"
    try:
        lmp = lammps.lammps(cmdargs=["-log", "none", "-screen", "none", "-nocite"])
    except OSError as exc:
        return False, f"liblammps does not load ({exc}); is the mpich wheel installed?"
    try:
        for style in ("gran/hooke/history", "granular"):
            if not lmp.has_style("pair", style):
                return False, f"this LAMMPS build lacks pair {style} (GRANULAR package)"
        return True, f"LAMMPS {lmp.version()}"
    finally:
        lmp.close()


def mpiexec() -> str | None:
    """Path of the mpich wheel's ``mpiexec`` (beside the running Python), or None."""
    for prefix in _prefix_dirs():
        exe = prefix / "bin" / "mpiexec"
        if exe.exists():
            return os.fspath(exe)
    return None

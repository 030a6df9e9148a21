"""Make the PyPI ``lammps`` wheel importable and find the ``mpiexec`` of the ``mpich`` wheel.

The ``mpich`` wheel puts ``libmpi.so.12`` in ``<venv>/lib``, which is not on the loader's path;
``liblammps.so`` needs it. :func:`preload_mpi` loads it once with ``RTLD_GLOBAL`` (ctypes) so that
``import lammps`` and ``lammps.lammps()`` work without ``LD_LIBRARY_PATH``. Call it before the
first ``import lammps``.

MPI ranks: ``<venv>/bin/mpiexec -n 2 <venv>/bin/python script.py`` runs two ranks; each rank
creates ``lammps.lammps()`` on MPI_COMM_WORLD (no mpi4py needed). OpenMP threads: the wheel has the
OPENMP package (``pair gran/hooke/history/omp``): pass ``-sf omp -pk omp <n>`` in ``cmdargs``.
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
    """(True, version) when ``lammps`` imports and starts with GRANULAR, else (False, reason)."""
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
        if not lmp.has_style("pair", "gran/hooke/history"):
            return False, "this LAMMPS build lacks the GRANULAR package (pair gran/hooke/history)"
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

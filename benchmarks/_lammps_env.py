"""LAMMPS environment for the benchmarks: the package's helpers (one copy of the logic).

See :mod:`granmix.campaign.backends.lammps.env`: ``preload_mpi`` makes the mpich wheel's
``libmpi.so.12`` loadable before ``import lammps``, ``lammps_status`` says whether LAMMPS runs,
``mpiexec`` finds the wheel's launcher.
"""

from granmix.campaign.backends.lammps.env import lammps_status, mpiexec, preload_mpi

__all__ = ["lammps_status", "mpiexec", "preload_mpi"]

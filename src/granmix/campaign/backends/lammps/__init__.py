"""LAMMPS as a second engine of the protocol (``engine.backend = "lammps"``).

:func:`run_lammps_experiment` runs a RunConfig's cell in LAMMPS (on ``mpi`` MPI ranks): the
plane-shear cell (frozen bottom plate, rigid servo-driven top plate, gravity; plane_driver.py)
or the Lees-Edwards bulk cell (bulk_driver.py), both run by :mod:`granmix.protocol` inside the
LAMMPS ranks (rank.py), and writes the same outputs as the numba engine:
``snapshots.h5`` in granmix's format and ``run.json`` with the same keys, so coarse graining,
fits and figures do not care which engine ran. Needs the optional ``lammps`` and ``mpich``
wheels (``pip install 'granmix[lammps]'``).
"""

from granmix.campaign.backends.lammps.env import lammps_status, mpiexec, preload_mpi


def __getattr__(name):
    # Lazy: the in-rank entry point (rank.py, on every MPI rank) imports this package too.
    if name == "run_lammps_experiment":
        from granmix.campaign.backends.lammps.run import run_lammps_experiment

        return run_lammps_experiment
    raise AttributeError(name)


__all__ = ["lammps_status", "mpiexec", "preload_mpi", "run_lammps_experiment"]

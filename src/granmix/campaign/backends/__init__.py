"""Engines other than granmix's own numba engine that run the same protocol (docs/design.md):
:mod:`.lammps`."""

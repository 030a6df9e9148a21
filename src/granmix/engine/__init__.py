"""granmix.engine: a verified soft-sphere DEM engine in numba (docs/contact-law.md).

Public API
----------
- :class:`State` (structure-of-arrays particles; ``State.from_arrays``, ``State.from_mixture``)
- :class:`Boundary` (periodic x, z; y 'bounded' | 'periodic' | 'lees_edwards') and
  :class:`PlanarWall` (flat frictional walls y = const)
- :class:`ContactLaw` (spec of sub-models) -> :func:`compile_contact_law` -> :class:`CompiledLaw`
- :func:`normal_stiffness` (k_n = 1e4 P d), :func:`contact_duration`,
  :func:`critical_time_step`, :func:`hertz_contact_duration`
- :class:`RigidGroup`, :class:`PressureServo` (frozen-particle plates, top-plate servo),
  :class:`BoxServo` (constant-pressure Lees-Edwards box)
- :class:`Simulation`: ``run(n_steps, callback, every)``, ``frame()``, ``time``,
  ``step_count``, ``mean_contact_number()``, ``set_group_velocity``, ``group_force``,
  ``group_mean_force``, ``export_state()`` / ``Simulation.from_state``, ``timings``.

Design notes
------------
- Contact law (docs/contact-law.md): normal (hooke | hertz), damping (MFIX restitution-based),
  tangential (linear_history | mindlin | none, history 'mfix' or 'projected'), rolling
  (none | MFIX MEW_R) are small ``@njit`` functions (``contact/models.py``) selected by integer
  codes inside module-level kernels; ``contact/pair.py`` composes them for one contact; the same
  function serves grain pairs, planar walls and frame output, so every path evaluates the same
  expressions. m* is computed per contact from the two particles' masses (frozen: inverse mass
  0, so m* = m_i), hence ``eta_n = 2 beta_ij sqrt(m* k_n)`` is exact for any PSD and equals
  MFIX's per-phase-pair table for monosized phases.
- Sign convention (MFIX): ``v_rel = v_i - v_j + (a_i w_i + a_j w_j) x n``, n from i to j;
  ``v_j - v_i`` for the translational part would make the dashpot attract
  (docs/departures.md#contact-law).
- Neighbours: cell list (cells >= 2 R_max + skin) + CSR Verlet half list with per-pair cutoff
  ``R_i + R_j + skin``; each pair's periodic image fixed at the build (one byte, ``images.py``;
  positions are wrapped only at builds, as LAMMPS' ghosts); rebuilt when the displacements
  relative to the fitted mean shear flow could have spent the skin (``skin.py``: a bound, any
  reference is safe; 3.5x fewer builds than ``2 max|x - x0| > skin`` on the shear-LE bench);
  particles sorted by cell at each rebuild (ids move with them; frames are in id order and
  wrapped); fixed capacity with overflow detection and regrowth. Tangential springs live in a
  table aligned with the list and are carried across rebuilds (keyed by the pair, sign flipped
  when the pair's order flips).
- Lees-Edwards: the offset is wrapped into [-Lx/2, Lx/2); crossing y shifts x by the offset and
  vx by -/+ gammadot Ly (LAMMPS ``remap v``).
- Parallelism: ``chunks`` (default ``threads``) contiguous row ranges balanced by pair count,
  one private force/torque buffer per chunk; the integrator hands each chunk the rows other
  chunks' pairs spilled into (``neighbours.spill_rows``), in chunk order: no atomics and
  bit-identical results for a given chunk count, whatever the thread count. The OpenMP
  threading layer is selected here (about 4 us per parallel region against about 200 us for
  TBB, docs/design.md#the-engine).
- Integrators: symplectic Euler (MFIX default) and velocity Verlet; many steps per compiled call
  (``loop.advance``), so Python runs only between rebuilds and callbacks. The kernels take
  their arrays in named-tuple bundles (``bundles.py``: grains, pair list, law tables, walls,
  groups, chunks), which ``Simulation.bundles()`` builds before each call. With forces
  evaluated at the latest velocities the two produce the same positions (leapfrog
  equivalence); velocity Verlet reports velocities at the same instant as positions, which is
  what energy bookkeeping needs.
- Shared machines: OpenMP's default wait policy spins; when other processes keep the cores
  busy a parallel region can cost ~1 ms instead of ~4 us. Set ``OMP_WAIT_POLICY=passive``
  (before the first parallel call) or use ``threads=1`` there; small systems default to one
  thread (``Simulation`` docstring).
- Instability guard: NaN/inf or an overlap above ``max_overlap_fraction`` (default 5 %) of the
  smaller diameter stops the run with InstabilityError naming step, pair and likely causes.
- Numba's on-disk cache keys a kernel on its own source file only, so a kernel inlining an
  edited ``contact/models.py`` would run stale code: :mod:`granmix.engine.cache_guard` drops
  the engine's cache files whenever any engine source changed (checked at import).
- Top-plate servo: :class:`PressureServo` (damped rigid-body equation by default, a
  proportional velocity law, or the "relative" law damped about the plate's running-mean
  velocity that the plane-shear cell uses in shear: docs/servo.md); :class:`BoxServo` holds
  sigma_yy of a Lees-Edwards box by affine rescaling of y
  (``d ln Ly/dt = (sigma_yy - P)/(K tau)``), ``sim.sigma_yy`` is its measure.
"""

import numba as _numba

# Select OpenMP before any parallel kernel runs (docs/design.md#the-engine: ~4 vs ~200 us).
# A user who set NUMBA_THREADING_LAYER explicitly keeps their choice.
if _numba.config.THREADING_LAYER in ("default", "", None):
    _numba.config.THREADING_LAYER = "omp"

from granmix.engine.boundary import Boundary, PlanarWall  # noqa: E402
from granmix.engine.cache_guard import guard_engine_cache  # noqa: E402
from granmix.engine.contact import (  # noqa: E402
    CompiledLaw,
    ContactLaw,
    compile_contact_law,
    normal_stiffness,
)
from granmix.engine.simulation import Simulation  # noqa: E402
from granmix.engine.state import BoxServo, PressureServo, RigidGroup, State  # noqa: E402
from granmix.engine.timestep import (  # noqa: E402
    contact_duration,
    critical_time_step,
    hertz_contact_duration,
)

guard_engine_cache()  # before any kernel loads its cached machine code


def threading_layer() -> str:
    """The numba threading layer in use (runs a tiny parallel kernel first if none ran yet)."""
    try:
        return _numba.threading_layer()
    except ValueError:  # no parallel region has run in this process yet
        import numpy as np

        from granmix.engine.boundary import BP_L, BP_SIZE
        from granmix.engine.bundles import Chunks, Grains
        from granmix.engine.integrate import integrate

        box = np.zeros(BP_SIZE)
        box[BP_L:BP_L + 3] = 1.0
        one = np.ones(1)
        grains = Grains(*(np.zeros((1, 3)) for _ in range(5)), one, one, one, one,
                        np.zeros(1, bool), np.zeros(1, np.int32), np.zeros((1, 4)))
        chunks = Chunks(np.array([0, 1]), np.zeros(2, np.int64), np.zeros(0, np.int64),
                        np.zeros((1, 1, 3)), np.zeros((1, 1, 3)), np.zeros((1, 4)),
                        np.zeros((1, 3)), np.zeros((1, 0, 3)))
        integrate(True, 0.0, False, 0.0, np.zeros(3), box, grains, chunks)
        return _numba.threading_layer()


__all__ = [
    "Boundary",
    "BoxServo",
    "CompiledLaw",
    "ContactLaw",
    "PlanarWall",
    "PressureServo",
    "RigidGroup",
    "Simulation",
    "State",
    "compile_contact_law",
    "contact_duration",
    "critical_time_step",
    "hertz_contact_duration",
    "normal_stiffness",
    "threading_layer",
]

"""The Simulation: owns state, configuration and hooks; compiled kernels do the steps.

Particles are stored in cell-sorted order (re-sorted at each neighbour rebuild); ids stay with
their particles and frames report particles in id order.
"""

from __future__ import annotations

import math
import time as _time
from collections.abc import Callable, Sequence

import numba
import numpy as np

from granmix.core.errors import InputError, InstabilityError
from granmix.core.frame import Contacts, Frame, Particles
from granmix.engine.boundary import (
    BP_L,
    BP_LY_AT_BUILD,
    BP_OFFSET,
    BP_OFFSET_AT_BUILD,
    BP_SERVO_GAIN,
    BP_SERVO_ON,
    BP_SERVO_P,
    BP_SIGMA_YY,
    BP_STRAIN_AT_BUILD,
    BP_STRAIN_OFFSET,
    PW_Y,
    Boundary,
)
from granmix.engine.bundles import (
    INTEGRATOR_EULER,
    INTEGRATOR_VERLET,
    PARTNER_WALL,
    STATUS_NAN,
    STATUS_OVERLAP,
    STATUS_REBUILD,
    Bundles,
    kernel_bundles,
)
from granmix.engine.contact.law import CompiledLaw, ContactLaw, compile_contact_law
from granmix.engine.contact.models import NORMAL_HOOKE
from granmix.engine.forces import GUARD_I, GUARD_J, GUARD_RATIO
from granmix.engine.images import new_shift_table
from granmix.engine.integrate import integrate
from granmix.engine.loop import advance, forces_now
from granmix.engine.neighbours import (
    assign_cells,
    balanced_chunks,
    build_half_list,
    cell_counts,
    collect_history,
    insert_history,
    spill_rows,
)
from granmix.engine.observe import contact_list, count_contacts
from granmix.engine.restart import export_arrays, restore_arrays
from granmix.engine.rigid import RigidGroupMixin, group_tables
from granmix.engine.skin import reference_flow, set_reference
from granmix.engine.state import GROUP_NONE, BoxServo, RigidGroup, State
from granmix.engine.timestep import DT_FACTOR, check_time_step, contact_duration

PARTICLES_PER_THREAD = 2000
_INTEGRATORS = {"euler": INTEGRATOR_EULER, "verlet": INTEGRATOR_VERLET}
_PER_PARTICLE = ("x", "v", "w", "f", "torque", "radius", "mass", "inv_mass", "inv_inertia",
                 "phase", "frozen", "id", "group", "xi_wall")


class Simulation(RigidGroupMixin):
    """A soft-sphere DEM system (docs/contact-law.md, docs/timestep.md).

    Parameters
    ----------
    state : State (copied)
    boundary : Boundary (copied: ``sim.boundary`` is this run's own, whose Lees-Edwards offset
        grows during runs and whose ``shear_rate`` may be changed between segments)
    law : CompiledLaw (from :func:`granmix.engine.compile_contact_law`)
    dt : time step [s]; default ``t_c/50`` (hooke; required for hertz). Refused above ``t_c/10``.
    gravity : (3,) [m/s^2]
    integrator : 'euler' (symplectic Euler, MFIX default) | 'verlet' (velocity Verlet)
    skin : Verlet skin [m]; default 0.1 x the mean diameter of the free grains
    threads : number of threads; default ``min(numba.get_num_threads(), N // 2000)``, at least 1
    chunks : number of force chunks (row ranges with private force buffers), default
        ``threads``. The arithmetic depends on the chunk count only: runs with the same chunks
        are bit-identical whatever the thread count (fewer threads than chunks is slower).
    max_overlap_fraction : the run stops with InstabilityError when an overlap exceeds this
        fraction of the smaller diameter (default 0.05)
    groups : rigid groups, index k for particles with ``state.group == k``
    box_servo : constant-pressure Lees-Edwards box (:class:`BoxServo`), y = 'lees_edwards' only
    """

    def __init__(self, state: State, boundary: Boundary, law: CompiledLaw, dt: float | None = None,
                 *, gravity=(0.0, 0.0, 0.0), integrator: str = "euler",
                 skin: float | None = None, threads: int | None = None,
                 chunks: int | None = None,
                 max_overlap_fraction: float = 0.05, groups: Sequence[RigidGroup] = (),
                 box_servo: BoxServo | None = None, _restore: dict | None = None):
        if integrator not in _INTEGRATORS:
            raise InputError("integrator", integrator, "'euler' or 'verlet'")
        if len(state) == 0:
            raise InputError("state", "0 particles", "at least one particle")
        if state.phase.max() >= law.n_phases:
            raise InputError("state.phase", int(state.phase.max()),
                             f"< {law.n_phases} (phases of the compiled law)")
        if not 0 < max_overlap_fraction < 1:
            raise InputError("max_overlap_fraction", max_overlap_fraction, "(0, 1)")
        self.boundary = boundary.copy()  # its Lees-Edwards offset advances with this run
        self.law = law
        self.groups = tuple(groups)
        self.integrator = integrator
        self.max_overlap_fraction = float(max_overlap_fraction)
        self.gravity = np.array(gravity, dtype=np.float64).reshape(3)
        # Auto: one thread per 2000 particles (a parallel region costs a few us, more when the
        # machine is oversubscribed; small systems run faster on one thread).
        auto = min(numba.get_num_threads(), max(1, len(state) // PARTICLES_PER_THREAD))
        self.threads = int(threads or auto)
        if not 1 <= self.threads <= numba.config.NUMBA_NUM_THREADS:
            raise InputError("threads", threads, f"1..{numba.config.NUMBA_NUM_THREADS}")
        self.n_chunks = int(chunks or self.threads)
        if not 1 <= self.n_chunks <= max(1, len(state)):
            raise InputError("chunks", chunks, f"1..{len(state)} (the number of particles)")
        free = ~state.frozen
        d_free = 2.0 * state.radius[free] if free.any() else 2.0 * state.radius
        self.skin = float(0.1 * d_free.mean() if skin is None else skin)
        if not self.skin > 0:
            raise InputError("skin", skin, "> 0 m")
        self.t_c = self._min_contact_duration(state)
        if dt is None:
            if not math.isfinite(self.t_c):
                raise InputError("dt", dt, "a value: t_c is not defined for this law")
            dt = self.t_c / DT_FACTOR
        self.dt = check_time_step(dt, self.t_c) if math.isfinite(self.t_c) else float(dt)
        self.time = 0.0
        self.step_count = 0
        self.timings = {"neighbour_s": 0.0, "advance_s": 0.0, "steps": 0, "rebuilds": 0}
        self.walls = boundary.wall_table(law)
        self._load_state(state)
        self.cutoff = 2.0 * float(self.radius.max()) + self.skin
        self._set_box_servo(box_servo)
        self._update_cells()
        self.groups_table, self.group_acc = group_tables(self.groups, self, law.k_n)
        self.offsets = np.zeros(len(self.x) + 1, np.int64)
        self._allocate_list(max(16, 8 * len(self.x)))
        if _restore is not None:
            restore_arrays(self, _restore)
        else:
            self._rebuild(first=True)
            if self.integrator == "verlet":
                self._prime_forces()

    @classmethod
    def from_mixture(cls, mixture, position, boundary: Boundary, *, k_n: float, phase=None,
                     law: ContactLaw | None = None, velocity=None, omega=None, frozen=None,
                     group=None, ids=None, friction_rule="mean", restitution=None,
                     **kwargs) -> Simulation:
        """Build state and law from arrays and a mixture in one call.

        ``phase`` defaults to 0 for every particle; ``law`` to the MFIX default
        :class:`ContactLaw`; ``k_n`` [N/m] (see :func:`granmix.engine.normal_stiffness`);
        other keywords go to the constructor.
        """
        position = np.asarray(position, dtype=np.float64).reshape(-1, 3)
        phase = np.zeros(len(position), np.int32) if phase is None else phase
        state = State.from_mixture(position, phase, mixture, velocity=velocity, omega=omega,
                                   frozen=frozen, group=group, ids=ids)
        compiled = compile_contact_law(law or ContactLaw(), mixture, k_n,
                                       friction_rule=friction_rule, restitution=restitution)
        return cls(state, boundary, compiled, **kwargs)

    # ----------------------------------------------------------------- set-up
    def _min_contact_duration(self, state: State) -> float:
        if self.law.law_i[0] != NORMAL_HOOKE:
            return math.inf
        free = ~state.frozen
        lightest = {int(p): float(state.mass[free & (state.phase == p)].min())
                    for p in np.unique(state.phase[free])}
        beta = self.law.beta
        t_c = math.inf
        for a, ma in lightest.items():
            for b, mb in lightest.items():
                t_c = min(t_c, contact_duration(self.law.k_n, ma * mb / (ma + mb), beta[a, b]))
            for b in np.unique(state.phase[state.frozen]):
                t_c = min(t_c, contact_duration(self.law.k_n, ma, beta[a, int(b)]))
            for w in self.boundary.walls:
                t_c = min(t_c, contact_duration(self.law.k_n, ma,
                                                0.5 * self.law.damping_prefactor(w.restitution)))
        return t_c

    def _set_box_servo(self, servo: BoxServo | None):
        params = self.boundary.params
        params[BP_SERVO_ON] = 0.0
        if servo is None:
            return
        if self.boundary.y_mode != "lees_edwards":
            raise InputError("box_servo", servo, "only with y = 'lees_edwards'")
        modulus = 10.0 * servo.pressure if servo.modulus is None else servo.modulus
        tau = 50.0 * self.t_c if servo.time_constant is None else servo.time_constant
        if not math.isfinite(tau):
            raise InputError("box_servo.time_constant", tau, "a value (t_c undefined here)")
        params[BP_SERVO_ON] = 1.0
        params[BP_SERVO_P] = servo.pressure
        params[BP_SERVO_GAIN] = 1.0 / (modulus * tau)

    def _update_cells(self):
        """Cell grid for the current box (its height may change under the box servo)."""
        lengths = self.boundary.lengths
        for axis, name in ((0, "x"), (1, "y"), (2, "z")):
            if (axis != 1 or self.boundary.y_periodic) and lengths[axis] < 2.0 * self.cutoff:
                raise InputError(f"boundary.L{name}", float(lengths[axis]),
                                 f">= 2 x the largest cutoff (2 R_max + skin) = "
                                 f"{2 * self.cutoff:.6g} m")
        self.ncell = cell_counts(self.boundary.params, self.cutoff)

    @property
    def sigma_yy(self) -> float:
        """sigma_yy measured at the last step by the box servo [Pa] (NaN without one)."""
        if self.boundary.params[BP_SERVO_ON] == 0.0:
            return math.nan
        return float(self.boundary.params[BP_SIGMA_YY])

    def _load_state(self, state: State):
        pos, vel = state.position.copy(), state.velocity.copy()
        self.boundary.wrap(pos, vel)
        n = len(state)
        self.x, self.v, self.w = pos, vel, state.omega.copy()
        self.f = np.zeros((n, 3))
        self.torque = np.zeros((n, 3))
        self.radius, self.mass = state.radius.copy(), state.mass.copy()
        self.inv_mass, self.inv_inertia = state.inv_mass, state.inv_inertia
        self.phase, self.frozen = state.phase.copy(), state.frozen.copy()
        self.id, self.group = state.id.copy(), state.group.copy()
        self.xi_wall = np.zeros((n, len(self.walls), 3))
        self.x0 = np.zeros((n, 4))  # position at the build, reference velocity (skin.py)
        self.x0[:, :3] = pos
        self.shift = new_shift_table()
        nch = self.n_chunks
        self.fbuf = np.zeros((nch, n, 3))
        self.tbuf = np.zeros((nch, n, 3))
        self.guard = np.zeros((nch, 4))
        self.report = np.zeros((nch, 3))
        self.wall_chunk = np.zeros((nch, len(self.walls), 3))
        self.wall_force_table = np.zeros((len(self.walls), 3))

    # ----------------------------------------------------------------- neighbours
    def _rebuild(self, first: bool = False):
        t0 = _time.perf_counter()
        n = len(self.x)
        # Positions drift out of the box between builds (images.py, skin.py): wrap now.
        self.boundary.wrap(self.x, self.v)
        params = self.boundary.params
        params[BP_OFFSET_AT_BUILD] = params[BP_OFFSET]
        params[BP_STRAIN_AT_BUILD] = params[BP_STRAIN_OFFSET]
        self._update_cells()
        cell_of = np.empty(n, np.int64)
        assign_cells(self.x, self.boundary.params, self.ncell, cell_of)
        order = np.argsort(cell_of, kind="stable")
        new_index = np.empty(n, np.int64)
        new_index[order] = np.arange(n)
        a, b, springs = collect_history(self.offsets, self.nbr, self.xi, new_index)
        for name in _PER_PARTICLE:
            setattr(self, name, np.ascontiguousarray(getattr(self, name)[order]))
        cell_of = cell_of[order]
        while True:
            total = build_half_list(self.x, self.radius, self.frozen, cell_of, params,
                                    self.ncell, self.skin, self.offsets, self.nbr, self.image)
            if total <= len(self.nbr):
                break
            self._allocate_list(int(1.5 * total) + 16)  # overflow: grow and redo
        insert_history(a, b, springs, self.offsets, self.nbr, self.image, self.xi)
        u0, rate, y_ref = self._reference_flow()
        set_reference(params, rate)
        self.x0 = np.empty((n, 4))
        self.x0[:, :3] = self.x
        self.x0[:, 3] = u0 + rate * (self.x[:, 1] - y_ref)
        params[BP_LY_AT_BUILD] = params[BP_L + 1]
        self._partition()
        self.timings["neighbour_s"] += _time.perf_counter() - t0
        if not first:
            self.timings["rebuilds"] += 1

    def _partition(self):
        """Row ranges of the chunks, the rows each spills into and the member rows of each
        rigid group (after a build or restore, i.e. whenever rows may have moved); the force
        buffers start empty (their rows may now belong to other chunks)."""
        self.chunks = balanced_chunks(self.offsets, self.n_chunks)
        self.spill_start, self.spill = spill_rows(self.chunks, self.offsets, self.nbr)
        self.fbuf[:] = 0.0
        self.tbuf[:] = 0.0
        members = np.nonzero(self.group != GROUP_NONE)[0]
        self.members = members[np.argsort(self.group[members], kind="stable")]
        counts = np.bincount(self.group[self.members], minlength=len(self.groups))
        self.group_start = np.concatenate([[0], np.cumsum(counts)]).astype(np.int64)

    def _reference_flow(self) -> tuple[float, float, float]:
        """The mean shear the rebuild criterion measures displacements against."""
        free = ~self.frozen
        return reference_flow(self.x[free, 1], self.v[free, 0])

    def _allocate_list(self, capacity: int):
        """Neighbour-list arrays for ``capacity`` pairs: j, image code, tangential spring."""
        self.nbr = np.zeros(capacity, np.int32)
        self.image = np.zeros(capacity, np.uint8)
        self.xi = np.zeros((capacity, 3))

    def bundles(self) -> Bundles:
        """The kernels' arguments over the current arrays (:mod:`granmix.engine.bundles`);
        valid until the next neighbour rebuild, which replaces the arrays."""
        return kernel_bundles(self, _INTEGRATORS[self.integrator])

    def _prime_forces(self):
        """Forces at the current state without moving (velocity Verlet needs them first)."""
        b = self.bundles()
        forces_now(b.settings.dt, b.box, b.grains, b.pairs, b.law, b.walls, b.chunks)
        integrate(True, 0.0, False, b.settings.dt, b.settings.gravity, b.box, b.grains, b.chunks)

    # ----------------------------------------------------------------- running
    def run(self, n_steps: int, callback: Callable[[Simulation], None] | None = None,
            every: int | None = None) -> None:
        """Advance ``n_steps`` steps; call ``callback(self)`` after every ``every`` steps."""
        n_steps = int(n_steps)
        if n_steps < 0:
            raise InputError("n_steps", n_steps, ">= 0")
        every = n_steps if every is None else int(every)
        if callback is not None and every <= 0:
            raise InputError("every", every, ">= 1")
        previous = numba.get_num_threads()
        done = 0
        try:
            while done < n_steps:
                seg = min(n_steps - done, every) if every > 0 else n_steps - done
                numba.set_num_threads(self.threads)  # callbacks may run numba code too
                self._advance(seg)
                done += seg
                if callback is not None:
                    numba.set_num_threads(previous)
                    callback(self)
        finally:
            numba.set_num_threads(previous)

    def _advance(self, n_steps: int):
        left = n_steps
        while left > 0:
            t0 = _time.perf_counter()
            steps, status = advance(left, *self.bundles())
            self.timings["advance_s"] += _time.perf_counter() - t0
            self.timings["steps"] += steps
            self.step_count += steps
            self.time += steps * self.dt
            left -= steps
            if status == STATUS_OVERLAP:
                self._raise_overlap()
            if status == STATUS_NAN:
                bad = ~np.all(np.isfinite(self.x) & np.isfinite(self.v), axis=1)
                ids = self.id[bad][:5].tolist()
                raise InstabilityError(
                    f"step {self.step_count}: non-finite position or velocity of particles "
                    f"{ids}; likely cause: dt = {self.dt:.4g} s too large (t_c = {self.t_c:.4g} s)"
                    f" or a non-finite input")
            if status == STATUS_REBUILD:
                self._rebuild()

    def _raise_overlap(self):
        t = int(np.argmax(self.guard[:, GUARD_RATIO]))
        ratio = self.guard[t, GUARD_RATIO]
        i, j = int(self.guard[t, GUARD_I]), int(self.guard[t, GUARD_J])
        who = (f"particles {self.id[i]} and {self.id[j]}" if j != PARTNER_WALL else
               f"particle {self.id[i]} and a planar wall")
        raise InstabilityError(
            f"step {self.step_count}: overlap of {who} reached {ratio:.4g} of the smaller "
            f"diameter (limit {self.max_overlap_fraction:g}); likely causes: dt = {self.dt:.4g} s "
            f"too large (t_c = {self.t_c:.4g} s), k_n = {self.law.k_n:.4g} N/m too soft for the "
            f"confining pressure (k_n = 1e4 P d keeps overlaps ~1e-4 d), or particles generated "
            f"overlapping")

    # ----------------------------------------------------------------- observation
    def wall_force(self, name: str) -> np.ndarray:
        """Force exerted by the grains on planar wall ``name`` at the last step [N] (3,)."""
        for k, w in enumerate(self.boundary.walls):
            if w.name == name:
                return self.wall_force_table[k].copy()
        raise InputError("wall", name, " | ".join(w.name for w in self.boundary.walls)
                         or "no planar walls")

    def mean_contact_number(self) -> float:
        """Contacts per free particle Z = (2 n_free-free + n_free-frozen) / N_free."""
        b = self.bundles()
        return float(count_contacts(b.box, b.grains, b.pairs))

    def frame(self) -> Frame:
        """The current instant as a core Frame (particles in id order)."""
        b = self.bundles()
        ci, cj, force, branch, point = contact_list(self.dt, b.box, b.grains, b.pairs, b.law)
        order = np.argsort(self.id, kind="stable")
        row = np.empty(len(order), np.int64)
        row[order] = np.arange(len(order))
        position, velocity = self.x[order], self.v[order]
        self.boundary.wrap(position, velocity)  # the engine's own may lie outside the box
        particles = Particles(self.id[order], self.phase[order], self.radius[order],
                              self.mass[order], position, velocity, self.w[order],
                              self.frozen[order])
        contacts = Contacts(row[ci], row[cj], force, branch, point)
        walls = {}
        for k, g in enumerate(self.groups):
            sel = self.group == k
            walls[f"{g.name}_y"] = float(self.x[sel, 1].mean()) if sel.any() else math.nan
            walls[f"{g.name}_force"] = self.group_force(g.name)
            walls[f"{g.name}_velocity"] = self.group_velocity(g.name)
        for k, w in enumerate(self.boundary.walls):
            walls[f"{w.name}_position"] = float(self.walls[k, PW_Y])
            walls[f"{w.name}_force"] = self.wall_force_table[k].copy()
        return Frame(self.time, self.boundary.box(), particles, contacts, walls)

    @property
    def n_pairs(self) -> int:
        """Pairs in the neighbour list."""
        return int(self.offsets[-1])

    @property
    def box_strain(self) -> float:
        """Accumulated Lees-Edwards strain (unwrapped offset / Ly)."""
        return self.boundary.params[BP_STRAIN_OFFSET] / self.boundary.params[BP_L + 1]

    def memory_bytes(self) -> int:
        """Bytes held in the engine's arrays."""
        return int(sum(a.nbytes for a in vars(self).values() if isinstance(a, np.ndarray)))

    # ----------------------------------------------------------------- restart
    def export_state(self) -> dict:
        """Everything needed to continue bit-identically: plain numpy arrays and scalars."""
        return export_arrays(self)

    @classmethod
    def from_state(cls, data: dict, boundary: Boundary, law: CompiledLaw, **kwargs) -> Simulation:
        """Continue from :meth:`export_state` output (same boundary walls, law, groups)."""
        state = State(position=data["x"], velocity=data["v"], omega=data["w"],
                      radius=data["radius"], mass=data["mass"], phase=data["phase"],
                      frozen=data["frozen"], id=data["id"], group=data["group"])
        kwargs.setdefault("dt", float(data["dt"]))
        kwargs.setdefault("skin", float(data["skin"]))
        kwargs.setdefault("integrator", str(data["integrator"]))
        kwargs.setdefault("chunks", int(data.get("chunks", data["threads"])))
        return cls(state, boundary, law, _restore=data, **kwargs)

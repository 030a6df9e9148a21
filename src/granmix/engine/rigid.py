"""Rigid groups of frozen particles: the kernel table and the servo defaults (docs/cells.md)."""

from __future__ import annotations

import math

import numpy as np

from granmix.core.errors import InputError
from granmix.engine.loop import (
    G_DAMP,
    G_FEXT,
    G_FILTER,
    G_FX,
    G_MASS,
    G_MEAN_VY,
    G_MODE,
    G_SIZE,
    G_SLOW_DAMP,
    G_VX,
    SERVO_DAMPED,
    SERVO_NONE,
    SERVO_PROPORTIONAL,
    SERVO_RELATIVE,
)

_MODE_CODES = {"damped": SERVO_DAMPED, "proportional": SERVO_PROPORTIONAL,
               "relative": SERVO_RELATIVE}


def group_tables(groups, sim, k_n: float):
    """(n_groups, G_SIZE) table and (n_groups, 4) force accumulators; sets member velocities."""
    table = np.zeros((len(groups), G_SIZE))
    acc = np.zeros((len(groups), 4))
    if len(sim.group) and sim.group.max() >= len(groups):
        raise InputError("state.group", int(sim.group.max()), f"< {len(groups)} (groups given)")
    for k, g in enumerate(groups):
        sel = sim.group == k
        n_members = int(sel.sum())
        if n_members == 0:
            raise InputError(f"groups[{g.name}]", "no particles", "at least one member")
        table[k, G_VX:G_VX + 3] = g.velocity
        servo = g.servo
        if servo is None:
            table[k, G_MODE] = SERVO_NONE
        else:
            mass = float(sim.mass[sel].sum()) if servo.mass is None else float(servo.mass)
            stiff = n_members * k_n
            table[k, G_MODE] = _MODE_CODES[servo.mode]
            table[k, G_FEXT] = servo.direction * servo.pressure * servo.area
            table[k, G_MASS] = mass
            if servo.damping is not None:
                damping = float(servo.damping)
            elif servo.mode == "damped":
                damping = 2.0 * math.sqrt(mass * stiff)
            else:
                damping = math.sqrt(mass * stiff)
            if not damping > 0:
                raise InputError(f"groups[{g.name}].servo.damping", damping, "> 0 kg/s")
            table[k, G_DAMP] = damping
            if servo.mode == "relative":
                table[k, G_FILTER] = float(servo.filter_time)
                table[k, G_MEAN_VY] = table[k, G_VX + 1]
                table[k, G_SLOW_DAMP] = float(servo.slow_damping)
        sim.v[sel] = table[k, G_VX:G_VX + 3]
        sim.w[sel] = 0.0
    return table, acc


class RigidGroupMixin:
    """Rigid-group methods of :class:`granmix.engine.Simulation` (needs ``groups``,
    ``groups_table``, ``group_acc``, ``group`` and ``v``)."""

    def group_index(self, name: str) -> int:
        for k, g in enumerate(self.groups):
            if g.name == name:
                return k
        raise InputError("group", name, " | ".join(g.name for g in self.groups) or "no groups")

    def set_group_velocity(self, name: str, vx=None, vy=None, vz=None) -> None:
        """Impose a group's velocity components [m/s] (between run segments)."""
        k = self.group_index(name)
        for a, val in enumerate((vx, vy, vz)):
            if val is not None:
                self.groups_table[k, G_VX + a] = float(val)
        sel = self.group == k
        self.v[sel] = self.groups_table[k, G_VX:G_VX + 3]

    def group_force(self, name: str) -> np.ndarray:
        """Contact force on the group at the last step [N] (3,)."""
        return self.groups_table[self.group_index(name), G_FX:G_FX + 3].copy()

    def group_mean_force(self, name: str, reset: bool = False) -> np.ndarray:
        """Mean contact force on the group over the steps since the last reset [N] (3,)."""
        k = self.group_index(name)
        acc = self.group_acc[k]
        mean = acc[:3] / max(acc[3], 1.0)
        if reset:
            acc[:] = 0.0
        return mean

    def group_velocity(self, name: str) -> np.ndarray:
        return self.groups_table[self.group_index(name), G_VX:G_VX + 3].copy()


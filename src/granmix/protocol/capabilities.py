"""What each engine can honour of a run config, declared once (docs/protocol.md#engines).

The config validator asks :func:`refusal` before a run starts, so a setting an engine cannot
honour is refused by name instead of being swapped for another one at run time; the drivers
carry the same :class:`Capabilities` (``driver.capabilities``).
"""

from __future__ import annotations

from dataclasses import dataclass


@dataclass(frozen=True)
class Capabilities:
    """Declared abilities of one engine.

    Attributes
    ----------
    checkpoint : writes checkpoints and resumes from them bit-identically
    integrators : the ``engine.integrator`` values it runs
    histories : the ``engine.contact.history`` (tangential spring) rules it runs
    rolling_resistance : honours ``engine.contact.mew_r > 0``
    clamp_normal : honours ``engine.contact.clamp_normal = true``
    sampling_target : measures the bulk while running, so it can sample to target errors and
        match the target inertial number
    """

    checkpoint: bool
    integrators: tuple[str, ...]
    histories: tuple[str, ...]
    rolling_resistance: bool
    clamp_normal: bool
    sampling_target: bool


ENGINES = {
    "numba": Capabilities(checkpoint=True, integrators=("symplectic_euler", "velocity_verlet"),
                          histories=("mfix", "projected"), rolling_resistance=True,
                          clamp_normal=True, sampling_target=True),
    # fix nve/sphere is velocity Verlet; pair gran/hooke/history and granular rotate the
    # tangential spring into the tangent plane (docs/validation.md#lammps).
    "lammps": Capabilities(checkpoint=False, integrators=("velocity_verlet",),
                           histories=("projected",), rolling_resistance=False,
                           clamp_normal=False, sampling_target=False),
}


def refusal(backend: str, *, integrator: str, history: str, mew_r: float,
            clamp_normal: bool, sampling_target: bool = False) -> str | None:
    """The first setting ``backend`` cannot honour, as one line naming the field, or None."""
    cap = ENGINES[backend]
    where = f"with engine.backend = {backend!r}"
    if integrator not in cap.integrators:
        return (f"engine.integrator = {integrator!r} is not available {where} "
                f"(allowed: {', '.join(map(repr, cap.integrators))})")
    if history not in cap.histories:
        return (f"engine.contact.history = {history!r} is not available {where} "
                f"(allowed: {', '.join(map(repr, cap.histories))})")
    if mew_r > 0 and not cap.rolling_resistance:
        return f"engine.contact.mew_r = {mew_r!r} is not available {where} (allowed: 0)"
    if clamp_normal and not cap.clamp_normal:
        return f"engine.contact.clamp_normal = true is not available {where} (allowed: false)"
    if sampling_target and not cap.sampling_target:
        return (f"sampling.target_mu_stderr / target_phi_stderr are not available {where} "
                "(it does not measure its snapshots while running: a fixed window)")
    return None

"""The plain description of one experiment's protocol (docs/protocol.md).

:class:`ProtocolSpec` holds every number the protocol needs, in the units of the run config
(times in the inertial time t_p, lengths of the protocol in shear strain or seconds), plus the
grain scales that turn a target inertial number into a drive speed. It is a frozen dataclass of
floats, so the LAMMPS ranks rebuild it from the job file (:meth:`from_job`) without pydantic;
:meth:`from_run_config` builds it from a validated RunConfig (duck-typed: this package does not
import the config layer).
"""

from __future__ import annotations

import math
from dataclasses import asdict, dataclass


def inertial_time(D43: float, rho_s: float, P: float) -> float:
    """t_p = D43 sqrt(rho_s / P) [s], the time scale of the inertial number."""
    return D43 * math.sqrt(rho_s / P)


@dataclass(frozen=True)
class ProtocolSpec:
    """Compaction, ramp, steady-state test and sampling of one run (docs/protocol.md).

    Attributes
    ----------
    pressure : confining pressure P [Pa]
    D43, rho_s : the mixture's D43 [m] and solid density [kg/m^3] (t_p and the drive speed)
    top_speed : drive V [m/s], or None to derive it from ``inertial_number``
    inertial_number : target I = V / H D43 / sqrt(P / rho_s) [-], or None
    compaction_time : under P with the shear off [t_p]
    ramp_strain : linear ramp of the drive from 0 [strain]
    steady_window_strain : window of the drift criterion [strain]
    steady_rel_tol : allowed half-window drift [-]
    max_transient_strain : longest wait for steady state [strain]
    interval_strain / interval_time : between snapshots (one of them, [strain] or [s])
    window_strain / window_time : sampled after steady state (one of them); with targets, the
        shortest window
    target_mu_stderr : stop sampling once stderr(mu) / mu is below this [-] (None: no target)
    target_phi_stderr : ... and stderr(phi) below this [-] (None: no target)
    max_window_strain : the longest window when sampling to a target [strain]
    match_inertial_number : rescale V until the bulk I of a steady window is the target
        (docs/protocol.md#matching-the-target-inertial-number)
    """

    pressure: float
    D43: float
    rho_s: float
    top_speed: float | None
    inertial_number: float | None
    compaction_time: float
    ramp_strain: float
    steady_window_strain: float
    steady_rel_tol: float
    max_transient_strain: float
    interval_strain: float | None
    interval_time: float | None
    window_strain: float | None
    window_time: float | None
    target_mu_stderr: float | None = None
    target_phi_stderr: float | None = None
    max_window_strain: float | None = None
    match_inertial_number: bool = False

    @property
    def targeted(self) -> bool:
        """Whether the window extends until target errors (docs/protocol.md)."""
        return self.target_mu_stderr is not None or self.target_phi_stderr is not None

    @property
    def t_p(self) -> float:
        """Inertial time t_p = D43 sqrt(rho_s / P) [s]."""
        return inertial_time(self.D43, self.rho_s, self.pressure)

    def drive_speed(self, gap: float) -> float:
        """V [m/s]: given, or from the target I: V = I H sqrt(P / rho_s) / D43 with H = gap."""
        if self.top_speed is not None:
            return self.top_speed
        return self.inertial_number * gap * math.sqrt(self.pressure / self.rho_s) / self.D43

    @classmethod
    def from_run_config(cls, cfg, D43: float, rho_s: float) -> ProtocolSpec:
        """From a validated :class:`granmix.config.run.RunConfig` and the mixture's scales."""
        p, s = cfg.protocol, cfg.sampling
        return cls(pressure=cfg.state.pressure, D43=D43, rho_s=rho_s,
                   top_speed=cfg.state.top_speed, inertial_number=cfg.state.inertial_number,
                   compaction_time=p.compaction_time, ramp_strain=p.ramp_strain,
                   steady_window_strain=p.steady_window_strain,
                   steady_rel_tol=p.steady_rel_tol, max_transient_strain=p.max_transient_strain,
                   interval_strain=s.interval_strain, interval_time=s.interval_time,
                   window_strain=s.window_strain, window_time=s.window_time,
                   target_mu_stderr=s.target_mu_stderr, target_phi_stderr=s.target_phi_stderr,
                   max_window_strain=s.max_window_strain,
                   match_inertial_number=bool(p.match_inertial_number))

    def to_job(self) -> dict:
        """JSON-ready fields (the LAMMPS job file)."""
        return asdict(self)

    @classmethod
    def from_job(cls, data: dict) -> ProtocolSpec:
        return cls(**data)

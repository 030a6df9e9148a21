"""Contact duration and the time-step rule (docs/timestep.md; MFIX DTSOLID).

``t_c = pi / sqrt(k_n/m* - (eta_n/(2 m*))^2)`` with ``eta_n = 2 beta sqrt(m* k_n)``, i.e.
``t_c = pi sqrt(m*/k_n) / sqrt(1 - beta^2)``; the default step is ``dt = t_c/50`` (minimum over
pairs) and a step above ``t_c/10`` is refused.
"""

from __future__ import annotations

import math

import numpy as np

from granmix.core.errors import InputError

DT_FACTOR = 50.0
MAX_DT_FRACTION = 0.1


def contact_duration(k_n: float, m_eff: float, beta: float) -> float:
    """Duration of a linear spring-dashpot contact t_c [s].

    Parameters
    ----------
    k_n : normal stiffness [N/m]
    m_eff : effective mass m* [kg]
    beta : damping ratio beta(e) [-] (0 <= beta < 1; 1 = critical damping, no rebound)
    """
    if not beta < 1.0:
        return math.inf
    return math.pi * math.sqrt(m_eff / k_n) / math.sqrt(1.0 - beta * beta)


def hertz_contact_duration(m_eff: float, r_eff: float, e_star: float, v_impact: float) -> float:
    """Elastic Hertz contact duration [s] at normal impact speed ``v_impact`` [m/s].

    ``t_c = 2 (delta_max / v) int_0^1 dx / sqrt(1 - x^(5/2))`` with
    ``delta_max = (15 m* v^2 / (16 E* sqrt(R*)))^(2/5)`` (Johnson 1985, sec. 11.4);
    the integral is ``(2/5) B(2/5, 1/2) = 1.47161...``.
    """
    delta_max = (15.0 * m_eff * v_impact**2 / (16.0 * e_star * math.sqrt(r_eff))) ** 0.4
    integral = 0.4 * math.gamma(0.4) * math.gamma(0.5) / math.gamma(0.9)
    return 2.0 * delta_max / v_impact * integral


def critical_time_step(k_n: float, m_eff, beta) -> float:
    """Smallest contact duration over the given pairs [s] (arrays broadcast together).

    Pass one entry per kind of pair present (grain-grain per phase pair with the lightest grains
    of each phase, grain-wall with m* = m_i); the step is this divided by :data:`DT_FACTOR`.
    """
    m_eff = np.asarray(m_eff, dtype=np.float64)
    beta = np.asarray(beta, dtype=np.float64)
    m_eff, beta = np.broadcast_arrays(m_eff, beta)
    durations = [contact_duration(k_n, float(a), float(b))
                 for a, b in zip(m_eff.ravel(), beta.ravel(), strict=True)]
    return min(durations) if durations else math.inf


def check_time_step(dt: float, t_c: float) -> float:
    """Return ``dt`` if ``0 < dt <= t_c/10``, else raise an InputError naming dt and the limit."""
    if not (dt > 0 and math.isfinite(dt)):
        raise InputError("dt", dt, "a finite number > 0 s")
    limit = MAX_DT_FRACTION * t_c
    if dt > limit:
        raise InputError("dt", dt, f"<= t_c/10 = {limit:.6g} s (t_c = {t_c:.6g} s; "
                                   f"default t_c/50 = {t_c / DT_FACTOR:.6g} s)")
    return float(dt)

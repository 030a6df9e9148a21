"""The user-facing contact-law spec and its compile step (docs/contact-law.md).

:class:`ContactLaw` names the sub-model of each slot with LAMMPS-style keywords and carries the
named coefficients; :func:`compile_contact_law` checks it against a mixture and produces the
integer codes and per-phase-pair arrays the kernels read (:class:`CompiledLaw`).

Damping. Since m* is computed at each contact from the two particles' actual masses (so a PSD
with many sizes works), ``eta_n = 2 beta_ij sqrt(m* k_n)`` is exact per pair; for monosized
phases this equals MFIX's per-phase-pair ``DES_ETAN`` table. For hertz the dashpot is LAMMPS'
``damping coeff_restitution``: ``eta_n = sqrt(5) beta_ij sqrt(m* k_hz sqrt(delta))`` (Tsuji-type
scaling with delta^(1/4), independent of the impact speed; measured: e = 0.5 -> 0.4999,
0.8 -> 0.8000 for C&O test 1 spheres, tests/engine).
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from typing import Literal

import numpy as np

from granmix.core.errors import InputError
from granmix.engine.contact import models as m
from granmix.materials import Mixture, damping_ratio, pair_tables
from granmix.materials.pairs import FrictionRule

_NORMAL = {"hooke": m.NORMAL_HOOKE, "hertz": m.NORMAL_HERTZ}
_TANGENTIAL = {"none": m.TANGENTIAL_NONE, "linear_history": m.TANGENTIAL_LINEAR_HISTORY,
               "mindlin": m.TANGENTIAL_MINDLIN}
_HISTORY = {"mfix": m.HISTORY_MFIX, "projected": m.HISTORY_PROJECTED}
_ROLLING = {"none": m.ROLLING_NONE, "mfix": m.ROLLING_MFIX}
_DAMPING = ("mfix",)


def _choice(field, value, table):
    if value not in table:
        raise InputError(f"contact_law.{field}", value, " | ".join(repr(k) for k in table))
    return table[value]


@dataclass(frozen=True)
class ContactLaw:
    """Which sub-model fills each slot of the contact law, and its named coefficients.

    Attributes
    ----------
    normal : 'hooke' (default, F = k_n delta) | 'hertz' (F = 4/3 E* sqrt(R*) delta^(3/2))
    damping : 'mfix' (restitution-based: eta_n = 2 beta(e) sqrt(m* k_n); hertz: see module doc)
    tangential : 'linear_history' (default, k_t = kt_factor k_n) | 'mindlin'
        (k_t = 8 G* sqrt(R* delta)) | 'none' (frictionless)
    history : 'mfix' (default: xi is never rotated) | 'projected' (normal part of xi removed
        each step, as LAMMPS)
    rolling : 'none' (default) | 'mfix' (torque -mew_r F_el w/|w|, MFIX MEW_R)
    kt_factor : k_t / k_n [-] (MFIX KT_FAC, default 2/7)
    etat_factor : eta_t / eta_n [-] (MFIX DES_ETAT_FAC, default 1/2)
    clamp_normal : clamp the total normal force at 0 (no tensile dashpot force); MFIX: False
    mew_r : rolling resistance length MEW_R [m]
    youngs_modulus : E [Pa] (hertz / mindlin only)
    poisson_ratio : nu [-] (hertz / mindlin only)
    """

    normal: Literal["hooke", "hertz"] = "hooke"
    damping: Literal["mfix"] = "mfix"
    tangential: Literal["linear_history", "mindlin", "none"] = "linear_history"
    history: Literal["mfix", "projected"] = "mfix"
    rolling: Literal["none", "mfix"] = "none"
    kt_factor: float = 2.0 / 7.0
    etat_factor: float = 0.5
    clamp_normal: bool = False
    mew_r: float = 0.0
    youngs_modulus: float | None = None
    poisson_ratio: float = 0.3


@dataclass(frozen=True)
class CompiledLaw:
    """Integer codes and arrays the kernels read; build it with :func:`compile_contact_law`.

    Attributes
    ----------
    spec : the ContactLaw it came from
    k_n : normal stiffness [N/m] (hooke)
    law_i : int64 (5,) codes (normal, tangential, history, rolling, clamp)
    law_f : float64 (4,) (k_n, kt_factor, etat_factor, mew_r)
    friction : (n, n) mu_ij [-]
    restitution : (n, n) e_ij [-]
    beta : (n, n) damping ratio beta(e_ij) [-]
    damp : (n, n) damping prefactor (2 beta for hooke, sqrt(5) beta for hertz) [-]
    e_star, g_star : (n, n) effective moduli between two grains [Pa] (0 unless hertz/mindlin)
    e_star_wall, g_star_wall : effective moduli against a rigid plane [Pa]
    """

    spec: ContactLaw
    k_n: float
    law_i: np.ndarray
    law_f: np.ndarray
    friction: np.ndarray
    restitution: np.ndarray
    beta: np.ndarray
    damp: np.ndarray
    e_star: np.ndarray
    g_star: np.ndarray
    e_star_wall: float
    g_star_wall: float

    @property
    def n_phases(self) -> int:
        return self.friction.shape[0]

    def damping_prefactor(self, restitution: float) -> float:
        """Damping prefactor of this law for a given restitution (used for planar walls)."""
        beta = damping_ratio(restitution)
        return 2.0 * beta if self.law_i[m.LI_NORMAL] == m.NORMAL_HOOKE else math.sqrt(5.0) * beta


def normal_stiffness(pressure: float, diameter: float, kappa: float = 1e4) -> float:
    """k_n = kappa P d [N/m] (paper: k_n = 1e4 P d; d = D43 by default for mixtures)."""
    for name, v in (("pressure", pressure), ("diameter", diameter), ("kappa", kappa)):
        if not (v > 0 and math.isfinite(v)):
            raise InputError(name, v, "a finite number > 0")
    return kappa * pressure * diameter


def compile_contact_law(spec: ContactLaw, mixture: Mixture, k_n: float, *,
                        friction_rule: FrictionRule = "mean",
                        restitution=None) -> CompiledLaw:
    """Check ``spec`` against ``mixture`` and produce the kernel-ready :class:`CompiledLaw`.

    Parameters
    ----------
    spec : ContactLaw
    mixture : Mixture (phases give mu_p and e; the pair tables use ``friction_rule``)
    k_n : normal stiffness [N/m] (one for every pair, docs/contact-law.md#stiffness; not hertz)
    friction_rule, restitution : passed to :func:`granmix.materials.pair_tables`
    """
    normal = _choice("normal", spec.normal, _NORMAL)
    tangential = _choice("tangential", spec.tangential, _TANGENTIAL)
    history = _choice("history", spec.history, _HISTORY)
    rolling = _choice("rolling", spec.rolling, _ROLLING)
    if spec.damping not in _DAMPING:
        raise InputError("contact_law.damping", spec.damping, " | ".join(map(repr, _DAMPING)))
    if not (k_n > 0 and math.isfinite(k_n)):
        raise InputError("k_n", k_n, "a finite number > 0 N/m")
    for name in ("kt_factor", "etat_factor"):
        v = getattr(spec, name)
        if not (v >= 0 and math.isfinite(v)):
            raise InputError(f"contact_law.{name}", v, "a finite number >= 0")
    if tangential == m.TANGENTIAL_LINEAR_HISTORY and not spec.kt_factor > 0:
        raise InputError("contact_law.kt_factor", spec.kt_factor, "> 0 with linear_history")
    if not (spec.mew_r >= 0 and math.isfinite(spec.mew_r)):
        raise InputError("contact_law.mew_r", spec.mew_r, "a finite length >= 0 m")
    needs_moduli = normal == m.NORMAL_HERTZ or tangential == m.TANGENTIAL_MINDLIN
    n = mixture.n_phases
    e_star = np.zeros((n, n))
    g_star = np.zeros((n, n))
    e_wall = g_wall = 0.0
    if needs_moduli:
        young, nu = spec.youngs_modulus, spec.poisson_ratio
        if young is None or not (young > 0 and math.isfinite(young)):
            raise InputError("contact_law.youngs_modulus", young, "> 0 Pa for hertz / mindlin")
        if not (-1.0 < nu < 0.5):
            raise InputError("contact_law.poisson_ratio", nu, "(-1, 0.5)")
        shear = young / (2.0 * (1.0 + nu))
        # One material: 1/E* = 2 (1 - nu^2)/E, 1/G* = 2 (2 - nu)/G; a rigid plane halves them.
        e_wall = young / (1.0 - nu * nu)
        g_wall = shear / (2.0 - nu)
        e_star[:] = 0.5 * e_wall
        g_star[:] = 0.5 * g_wall
    tables = pair_tables(mixture, friction_rule=friction_rule, restitution=restitution)
    factor = 2.0 if normal == m.NORMAL_HOOKE else math.sqrt(5.0)
    law_i = np.array([normal, tangential, history, rolling, int(bool(spec.clamp_normal))],
                     dtype=np.int64)
    law_f = np.array([k_n, spec.kt_factor, spec.etat_factor, spec.mew_r], dtype=np.float64)
    return CompiledLaw(spec, float(k_n), law_i, law_f, tables.friction.copy(),
                       tables.restitution.copy(), tables.damping_ratio.copy(),
                       factor * tables.damping_ratio, e_star, g_star, e_wall, g_wall)

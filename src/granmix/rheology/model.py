"""The paper's closed-form rheology of granular mixtures (docs/model.md).

Every law is a small pure function; docstrings cite the equation of Breard, Fullard & Dufek
("The Rheology of Granular Mixtures with Varying Size, Density, Particle Friction and Flow
Geometry"), numbered as in its LaTeX source:

- (8)  mu(I) = mu1 + (mu2 - mu1) / (1 + I0 / I)
- (9)  phi(I) = phic - a I^gamma
- (10)-(15) monodisperse 5 mm parameters
- (16)-(21) friction law (monodisperse, as functions of mu_p)
- density mixtures: the monodisperse curves with I built on rho_s
- (22)-(27) friction mixtures: volume-weighted mu1, mu2, I0, phic; a, gamma friction-free
- (28)-(33) size mixtures: X = sum eps_i X_i + C1 + C2 delta + C3 S delta^2 (Table I)
- (34) Kim-Kamrin scaling ln(mu Theta^(1/6)) = cubic in ln I
- (35) modified scaling ln(mu Theta^(1/6) / phi^2) = cubic in ln I

Every function takes ``laws``: the paper's coefficients (``PAPER_LAWS``, the default) or a
calibration's (:class:`Laws`, docs/calibration.md).

Per-phase coefficients (the choice ``predict`` must make): each phase i gets its own X_i before
the volume average. The paper fitted its size mixtures with mu_p = 0.53 grains against the
monodisperse reference values (its source comments read ``phicmixer = 0.5857 + ...``), and its
friction mixtures against the friction law. ``phase_law="auto"`` (default) does exactly that:
a phase with the reference friction 0.53 uses eqs. (10)-(15), any other phase eqs. (16)-(21).
``phase_law="friction"`` uses the friction law for every phase (continuous in mu_p; at
mu_p = 0.53 it gives mu1 = 0.4589 instead of 0.4607), ``phase_law="monodisperse"`` ignores
friction. For friction mixtures the paper states that a and gamma do not depend on friction
(a^mix = a^H = a^L) while its friction law makes gamma depend on mu_p; granmix volume-averages
a and gamma like the other parameters, which keeps one rule for all six and reduces to the
paper's statement whenever the phases share a and gamma.
"""

from __future__ import annotations

import math
from dataclasses import asdict, dataclass, field
from typing import Literal

import numpy as np

from granmix.core.errors import InputError
from granmix.materials.mixture import Mixture, PSDWeighting

PhaseLaw = Literal["auto", "friction", "monodisperse"]

#: Particle friction of the paper's reference grains (eqs. 10-15 were fitted with it).
REFERENCE_FRICTION = 0.53
PARAM_NAMES = ("mu1", "mu2", "I0", "phic", "a", "gamma")


@dataclass(frozen=True)
class RheologyParams:
    """The six parameters of mu(I) (eq. 8) and phi(I) (eq. 9), all dimensionless."""

    mu1: float
    mu2: float
    I0: float
    phic: float
    a: float
    gamma: float

    def as_dict(self) -> dict[str, float]:
        return asdict(self)

    def mu(self, I):
        """mu(I) with these parameters (eq. 8)."""
        return mu_of_I(I, self.mu1, self.mu2, self.I0)

    def phi(self, I):
        """phi(I) with these parameters (eq. 9)."""
        return phi_of_I(I, self.phic, self.a, self.gamma)


#: Monodisperse 5 mm, rho 1050, mu_p 0.53, e 0.6 (eqs. 10-15); size independent over 1.75-5 mm.
MONODISPERSE = RheologyParams(mu1=0.4607, mu2=1.1223, I0=0.6253, phic=0.5858, a=0.0939,
                              gamma=0.8180)

#: Table I: size-mixture corrections (C1, C2, C3) for mu1, mu2, I0 and (D1, D2, D3) for
#: phic, a, gamma (eqs. 28-33).
SIZE_CORRECTIONS: dict[str, tuple[float, float, float]] = {
    "mu1": (-0.002243, 0.03100, 0.003543),
    "mu2": (-0.09007, 0.3527, -0.7073),
    "I0": (-0.1926, 0.6418, -1.040),
    "phic": (0.0002977, 0.05430, 0.1195),
    "a": (-0.007443, 0.04073, 0.08477),
    "gamma": (0.006517, -0.5353, -0.1435),
}

#: Cubic coefficients (c3, c2, c1, c0) in L = ln I of eqs. (34) and (35).
# The span of the paper's data the laws were fitted on: top-plate speeds 1e-4 to 32 m/s at
# P = 2 kPa in a bed of ~20 D43 give I from ~4e-6 to ~1; friction 0.09 <= mu_p <= 0.8; size
# ratios up to ~3 (delta <= 0.36). Outside it the laws extrapolate (phi(I) turns negative near
# I ~ 1e2): predict says so (docs/model.md#range).
FITTED_I_RANGE = (4e-6, 1.0)
FITTED_FRICTION_RANGE = (0.09, 0.8)
FITTED_MAX_DELTA = 0.36

KIM_KAMRIN_CUBIC = (0.0013, 0.0315, 0.5276, -0.6357)
MODIFIED_CUBIC = (0.0024, 0.0543, 0.6704, 0.7036)
SCALING_EXPONENT = 1.0 / 6.0


def mu_of_I(I, mu1: float, mu2: float, I0: float):
    """Stress ratio mu(I) = mu1 + (mu2 - mu1) / (1 + I0 / I) [-] (eq. 8)."""
    I = np.asarray(I, dtype=float)
    return mu1 + (mu2 - mu1) / (1.0 + I0 / I)


def I_of_mu(mu, mu1: float, mu2: float, I0: float) -> np.ndarray:
    """Eq. (8) solved for I: I0 (mu - mu1) / (mu2 - mu) [-] for mu1 < mu < mu2; 0 for
    mu <= mu1 (no flow), inf for mu >= mu2 (no steady flow), NaN for NaN."""
    mu = np.asarray(mu, float)
    with np.errstate(divide="ignore", invalid="ignore"):
        out = np.where(mu < mu2, I0 * (mu - mu1) / (mu2 - mu), np.inf)
    return np.where(np.isnan(mu), np.nan, np.where(mu <= mu1, 0.0, out))


def phi_of_I(I, phic: float, a: float, gamma: float):
    """Solid fraction phi(I) = phic - a I^gamma [-] (eq. 9)."""
    I = np.asarray(I, dtype=float)
    return phic - a * I**gamma


@dataclass(frozen=True)
class FrictionLaw:
    """Coefficients of the friction law's forms (eqs. 16-21), mu_p the particle friction [-]:

    mu1 = A + B exp(-k mu_p); mu2 = const; I0 = A + B mu_p;
    phic = A + B exp(-k mu_p); a = const; gamma = A + B mu_p.
    """

    mu1: tuple[float, float, float]
    mu2: float
    I0: tuple[float, float]
    phic: tuple[float, float, float]
    a: float
    gamma: tuple[float, float]

    def __call__(self, mu_p: float) -> RheologyParams:
        (m1, m2, m3), (i1, i2) = self.mu1, self.I0
        (p1, p2, p3), (g1, g2) = self.phic, self.gamma
        return RheologyParams(
            mu1=m1 + m2 * math.exp(-m3 * mu_p), mu2=self.mu2, I0=i1 + i2 * mu_p,
            phic=p1 + p2 * math.exp(-p3 * mu_p), a=self.a, gamma=g1 + g2 * mu_p)


#: The printed friction law (eqs. 16-21), fitted for 0.09 <= mu_p <= 0.8.
PAPER_FRICTION_LAW = FrictionLaw(mu1=(0.4674, -0.2199, 6.1427), mu2=1.0806,
                                 I0=(0.7306, -0.2701), phic=(0.5826, 0.0457, 4.4828),
                                 a=0.0952, gamma=(0.9249, -0.2098))


@dataclass(frozen=True)
class Laws:
    """One set of coefficients for every closed-form law: the paper's (``PAPER_LAWS``, the
    default everywhere) or a calibration's (:mod:`granmix.rheology.calibration_file`).

    ``friction`` or ``size_corrections`` is None when a calibration could not derive that law;
    a prediction that needs it is then refused rather than silently filled with the paper's.
    """

    monodisperse: RheologyParams = MONODISPERSE
    friction: FrictionLaw | None = PAPER_FRICTION_LAW
    size_corrections: dict[str, tuple[float, float, float]] | None = field(
        default_factory=lambda: dict(SIZE_CORRECTIONS))
    reference_friction: float = REFERENCE_FRICTION
    kim_kamrin_cubic: tuple[float, float, float, float] = KIM_KAMRIN_CUBIC
    modified_cubic: tuple[float, float, float, float] = MODIFIED_CUBIC
    scaling_exponent: float = SCALING_EXPONENT
    source: str = "paper"


#: The paper's coefficients of every law (the default of every function here).
PAPER_LAWS = Laws()


def friction_law(mu_p: float) -> RheologyParams:
    """Monodisperse parameters as functions of the particle friction mu_p (eqs. 16-21).

    mu1 = 0.4674 - 0.2199 exp(-6.1427 mu_p); mu2 = 1.0806; I0 = 0.7306 - 0.2701 mu_p;
    phic = 0.5826 + 0.0457 exp(-4.4828 mu_p); a = 0.0952; gamma = 0.9249 - 0.2098 mu_p.
    Fitted for 0.09 <= mu_p <= 0.8 (the equations as printed; docs/model.md#friction-law).
    """
    return PAPER_FRICTION_LAW(mu_p)


def phase_params(mu_p: float, phase_law: PhaseLaw = "auto",
                 laws: Laws | None = None) -> RheologyParams:
    """Coefficients X_i of one phase before mixing (see the module docstring for the choice);
    ``laws``: whose coefficients (default: the paper's)."""
    laws = PAPER_LAWS if laws is None else laws
    if phase_law not in ("auto", "friction", "monodisperse"):
        raise InputError("phase_law", phase_law, "'auto', 'friction' or 'monodisperse'")
    if phase_law == "monodisperse" or (
            phase_law == "auto" and abs(mu_p - laws.reference_friction) < 1e-12):
        return laws.monodisperse
    if laws.friction is None:
        raise InputError("coefficients.friction_law", f"not calibrated ({laws.source})",
                         f"a calibration with a friction law, or phases at the reference "
                         f"friction mu_p = {laws.reference_friction:g}")
    return laws.friction(mu_p)


def volume_weighted(params: list[RheologyParams], eps) -> RheologyParams:
    """sum_i eps_i X_i for each of the six parameters: the friction-mixture rule (eqs. 22-27)
    and the first term of the size-mixture rule (eqs. 28-33)."""
    eps = np.asarray(eps, dtype=float)
    return RheologyParams(**{
        k: float(np.dot(eps, [getattr(p, k) for p in params])) for k in PARAM_NAMES
    })


def size_correction(name: str, delta: float, S: float, corrections=None) -> float:
    """C1 + C2 delta + C3 S delta^2 for parameter ``name`` (Table I, eqs. 28-33) [-]
    (``corrections``: a calibration's table; default the paper's)."""
    c1, c2, c3 = (SIZE_CORRECTIONS if corrections is None else corrections)[name]
    return c1 + c2 * delta + c3 * S * delta**2


def size_corrected(base: RheologyParams, delta: float, S: float,
                   laws: Laws | None = None) -> RheologyParams:
    """Add the size-mixture corrections to volume-weighted parameters (eqs. 28-33).

    The corrections apply to mixtures of more than one grain size only: for delta = 0
    (monodisperse, density and friction mixtures) the base parameters are returned unchanged,
    because Table I's constant terms C1, D1 are fit offsets of the size-mixture data, not of the
    monodisperse set. So the model steps by C1 (D1) between one size and two sizes however close:
    that step is the paper's fit, not rounding, because ``Mixture`` returns delta = 0 exactly for
    diameters equal within ``SAME_SIZE_TOLERANCE`` (docs/model.md#size-corrections).
    """
    if delta == 0.0:
        return base
    laws = PAPER_LAWS if laws is None else laws
    if laws.size_corrections is None:
        raise InputError("coefficients.size_corrections", f"not calibrated ({laws.source})",
                         "a calibration with size corrections, or a mixture of one size")
    return RheologyParams(**{
        k: getattr(base, k) + size_correction(k, delta, S, laws.size_corrections)
        for k in PARAM_NAMES
    })


def mixture_params(mixture: Mixture, *, phase_law: PhaseLaw = "auto",
                   psd_weighting: PSDWeighting = "number",
                   laws: Laws | None = None) -> RheologyParams:
    """The six parameters of any mixture: per-phase X_i, volume weighted, size corrected.

    Density enters only through rho_s in the inertial number (paper sec. III.B), so it does not
    appear here.
    """
    per_phase = [phase_params(p.friction, phase_law, laws) for p in mixture.phases]
    base = volume_weighted(per_phase, mixture.volume_fractions)
    return size_corrected(base, mixture.polydispersity(psd_weighting),
                          mixture.skewness(psd_weighting), laws)


@dataclass(frozen=True)
class Prediction:
    """Result of :func:`predict`: mixture statistics, parameters and the curves at I."""

    mixture: dict[str, float]
    params: RheologyParams
    I: np.ndarray
    mu: np.ndarray
    phi: np.ndarray
    warnings: tuple[str, ...] = ()

    def as_dict(self) -> dict:
        """JSON-ready dict: {"mixture": {...}, "params": {...}, "points": [{I, mu, phi}],
        "warnings": [...]} (warnings: where the laws extrapolate, see outside_fitted_range)."""
        return {
            "mixture": dict(self.mixture),
            "params": self.params.as_dict(),
            "points": [{"I": float(i), "mu": float(m), "phi": float(p)}
                       for i, m, p in zip(self.I, self.mu, self.phi, strict=True)],
            "warnings": list(self.warnings),
        }


def outside_fitted_range(stats: dict[str, float], I) -> list[str]:
    """Sentences naming each input outside the span the paper's laws were fitted on.

    ``stats`` is ``Mixture.summary()``; I the inertial numbers [-]. Empty when all lie inside
    FITTED_I_RANGE, FITTED_FRICTION_RANGE and delta <= FITTED_MAX_DELTA.
    """
    notes = []
    I = np.atleast_1d(np.asarray(I, dtype=float))
    lo, hi = FITTED_I_RANGE
    out = I[(I < lo) | (I > hi)]
    if out.size:
        values = ", ".join(f"{v:.3g}" for v in out)
        notes.append(f"I = {values} lies outside the fitted range {lo:g} <= I <= {hi:g}: "
                     "the laws are extrapolated there")
    f_lo, f_hi = FITTED_FRICTION_RANGE
    if not f_lo <= stats["mu_p"] <= f_hi:
        notes.append(f"mu_p = {stats['mu_p']:.3g} lies outside the fitted range "
                     f"{f_lo:g} <= mu_p <= {f_hi:g}")
    if stats["delta"] > FITTED_MAX_DELTA:
        notes.append(f"delta = {stats['delta']:.3g} lies above the fitted range "
                     f"(delta <= {FITTED_MAX_DELTA:g}, size ratios up to ~3)")
    return notes


def predict(mixture: Mixture, I, *, phase_law: PhaseLaw = "auto",
            psd_weighting: PSDWeighting = "number", laws: Laws | None = None) -> Prediction:
    """mu(I) and phi(I) of a mixture by the closed-form laws (the paper's, or ``laws``).

    Parameters
    ----------
    mixture : Mixture
    I : array_like
        Inertial numbers I = gammadot D43 / sqrt(P / rho_s) [-], each > 0.
    """
    I = np.atleast_1d(np.asarray(I, dtype=float))
    bad = ~(np.isfinite(I) & (I > 0))
    if np.any(bad):
        raise InputError("I", float(I[bad][0]), "finite numbers > 0")
    params = mixture_params(mixture, phase_law=phase_law, psd_weighting=psd_weighting,
                            laws=laws)
    stats = mixture.summary(psd_weighting)
    check_params(params, stats)
    # The fitted span is known for the paper's laws; a calibration carries its own campaign's.
    notes = outside_fitted_range(stats, I) if laws is None else []
    return Prediction(stats, params, I, params.mu(I), params.phi(I), tuple(notes))


def check_params(params: RheologyParams, stats: dict[str, float] | None = None) -> None:
    """Refuse parameters outside the physical range of the laws (extrapolation too far).

    mu(I) needs 0 < mu1 < mu2 and I0 > 0; phi(I) needs 0 < phic < 0.74 (below FCC), a >= 0
    and gamma > 0. The paper's laws were fitted for 0.09 <= mu_p <= 0.8 and size ratios up to
    about 3 (delta <= 0.36): far outside, the linear corrections can break these bounds.
    """
    p = params
    problems = []
    if not (0.0 < p.mu1 < p.mu2):
        problems.append(f"mu1 = {p.mu1:.4g}, mu2 = {p.mu2:.4g} (need 0 < mu1 < mu2)")
    if not p.I0 > 0.0:
        problems.append(f"I0 = {p.I0:.4g} (need > 0)")
    if not (0.0 < p.phic < 0.74):
        problems.append(f"phic = {p.phic:.4g} (need in (0, 0.74))")
    if not (p.a >= 0.0 and p.gamma > 0.0):
        problems.append(f"a = {p.a:.4g}, gamma = {p.gamma:.4g} (need a >= 0, gamma > 0)")
    if problems:
        where = ""
        if stats:
            where = (f" (mu_p = {stats['mu_p']:.3g}, delta = {stats['delta']:.3g}, "
                     f"S = {stats['S']:.3g}; fitted for 0.09 <= mu_p <= 0.8, delta <= 0.36)")
        raise InputError("mixture", "outside the model's range" + where,
                         "a mixture whose predicted parameters are physical: "
                         + "; ".join(problems))


def _cubic(L, coeffs) -> np.ndarray:
    c3, c2, c1, c0 = coeffs
    return ((c3 * L + c2) * L + c1) * L + c0


def kim_kamrin_scaling(I, coeffs=KIM_KAMRIN_CUBIC):
    """f(I) = mu Theta^(1/6) = exp(0.0013 L^3 + 0.0315 L^2 + 0.5276 L - 0.6357), L = ln I
    (eq. 34, after Kim & Kamrin 2020)."""
    return np.exp(_cubic(np.log(np.asarray(I, dtype=float)), coeffs))


def modified_scaling(I, coeffs=MODIFIED_CUBIC):
    """f(I) = mu Theta^(1/6) / phi^2 = exp(0.0024 L^3 + 0.0543 L^2 + 0.6704 L + 0.7036),
    L = ln I (eq. 35, the paper's modified scaling)."""
    return np.exp(_cubic(np.log(np.asarray(I, dtype=float)), coeffs))


def mu_from_scaling(I, Theta, phi, *, p: float = SCALING_EXPONENT, coeffs=MODIFIED_CUBIC):
    """mu predicted from (I, Theta, phi) by the modified law: mu = phi^2 f(I) / Theta^p
    (eq. 35 solved for mu; paper Fig. 8)."""
    Theta = np.asarray(Theta, dtype=float)
    phi = np.asarray(phi, dtype=float)
    return phi**2 * modified_scaling(I, coeffs) / Theta**p


def mu_from_kim_kamrin(I, Theta, *, p: float = SCALING_EXPONENT, coeffs=KIM_KAMRIN_CUBIC):
    """mu predicted from (I, Theta) by the Kim-Kamrin law: mu = f(I) / Theta^p (eq. 34)."""
    return kim_kamrin_scaling(I, coeffs) / np.asarray(Theta, dtype=float) ** p

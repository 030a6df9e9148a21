"""The campaign table a calibration reads, and the family of each sweep in it.

One row per run (docs/calibration.md, "The campaign table"):

- ``sweep``: the sweep's label (one mixture per sweep);
- ``I``, ``mu``, ``phi`` and optionally ``Theta`` [-], each optionally with ``<name>_stderr``;
- the mixture descriptors: ``D43`` [m], ``rho_s`` [kg/m^3] and ``mu_p`` [-] (volume means),
  ``delta`` and ``S`` (polydispersity and skewness of the radii, the paper's Methods), and
  ``phases``: a JSON list of ``{"diameter" [m], "density" [kg/m^3], "friction" [-],
  "fraction" [-, by volume]}``, one per phase.

The family of a sweep is read from its phases (fraction > 0), never from its label:

========================  ==============================================================
``monodisperse``          one diameter, one density, one friction (paper sets 1a-1c)
``density_mixture``       one diameter and friction, several densities (set 1d)
``friction_mixture``      one diameter, several frictions (set 1e)
``size_mixture``          several diameters, one friction (sets 2a, 2b)
``other``                 anything else (e.g. size and friction mixed): used by no law
========================  ==============================================================
"""

from __future__ import annotations

import json
from collections import Counter
from dataclasses import dataclass

import numpy as np

from granmix.core.errors import InputError
from granmix.materials import Phase
from granmix.materials.mixture import Mixture, PSDWeighting

FAMILIES = ("monodisperse", "density_mixture", "friction_mixture", "size_mixture", "other")
REQUIRED = ("sweep", "I", "mu", "phi", "D43", "rho_s", "mu_p", "delta", "S", "phases")
#: The paper's reference grains (eqs. 10-15): preferred when several frictions tie.
PREFERRED_FRICTION = 0.53
_SAME = 1e-9  # relative difference below which two phase properties are the same value


def mixture_descriptors(mixture: Mixture, weighting: PSDWeighting = "number") -> dict:
    """The descriptor columns of one run of ``mixture`` (module docstring)."""
    stats = mixture.summary(weighting)
    phases = [{"diameter": p.diameter, "density": p.density, "friction": p.friction,
               "fraction": float(f)}
              for p, f in zip(mixture.phases, mixture.fractions, strict=True)]
    return {"D43": stats["D43"], "rho_s": stats["rho_s"], "mu_p": stats["mu_p"],
            "delta": stats["delta"], "S": stats["S"], "n_phases": len(phases),
            "phases": json.dumps(phases)}


def _distinct(values) -> list[float]:
    out: list[float] = []
    for v in sorted(values):
        if not out or abs(v - out[-1]) > _SAME * max(1.0, abs(v)):
            out.append(float(v))
    return out


@dataclass(frozen=True)
class SweepInfo:
    """What a calibration needs to know about one sweep."""

    label: str
    family: str
    diameters: tuple[float, ...]
    densities: tuple[float, ...]
    frictions: tuple[float, ...]
    fractions: tuple[float, ...]  # of the phases, by volume, in the order of phase_frictions
    phase_frictions: tuple[float, ...]
    D43: float
    rho_s: float
    mu_p: float
    delta: float
    S: float
    rows: np.ndarray  # row indices into the table

    @property
    def friction(self) -> float:
        """The single friction of a one-friction sweep (NaN for friction mixtures)."""
        return self.frictions[0] if len(self.frictions) == 1 else float("nan")

    @property
    def density(self) -> float:
        return self.densities[0] if len(self.densities) == 1 else float("nan")


def _phases(label: str, raw) -> list[dict]:
    try:
        phases = json.loads(raw) if isinstance(raw, str) else list(raw)
        ok = all(float(p["fraction"]) >= 0 and float(p["diameter"]) > 0 for p in phases)
    except (TypeError, ValueError, KeyError):
        ok, phases = False, []
    if not ok or not phases:
        raise InputError(f"campaign table: phases of sweep {label!r}", raw,
                         "a JSON list of {diameter, density, friction, fraction}")
    return [p for p in phases if float(p["fraction"]) > 0]


def phases_mixture(label: str, raw) -> Mixture:
    """The Mixture of a campaign row's ``phases`` column (volume fractions)."""
    phases = _phases(label, raw)
    return Mixture(tuple(Phase(name=str(k), diameter=float(p["diameter"]),
                               density=float(p["density"]), friction=float(p["friction"]))
                         for k, p in enumerate(phases)),
                   tuple(float(p["fraction"]) for p in phases))


def sweep_mixtures(table, sweeps=None) -> dict[str, Mixture]:
    """Label -> Mixture of every sweep (``sweeps``: :func:`classify`'s, built if not given)."""
    sweeps = classify(table) if sweeps is None else sweeps
    return {s.label: phases_mixture(s.label, table["phases"].iloc[s.rows[0]]) for s in sweeps}


def check_table(table) -> None:
    """Refuse a table without the columns, or with the wrong values, that a calibration needs."""
    missing = [c for c in REQUIRED if c not in table.columns]
    if missing:
        raise InputError("campaign table", f"no column {missing[0]!r}",
                         "columns " + ", ".join(REQUIRED) + " (docs/calibration.md)")
    if len(table) == 0:
        raise InputError("campaign table", "no rows", "at least one run")
    for col in ("I", "mu", "phi", "D43", "rho_s"):
        v = table[col].to_numpy(dtype=float)
        bad = ~(np.isfinite(v) & (v > 0))
        if bad.any():
            k = int(np.flatnonzero(bad)[0])
            raise InputError(f"campaign table: {col}", f"{v[k]} in row {k}", "finite numbers > 0")


def classify(table) -> list[SweepInfo]:
    """One :class:`SweepInfo` per sweep label, in the order the labels first appear."""
    check_table(table)
    labels = table["sweep"].astype(str).to_numpy()
    out = []
    for label in dict.fromkeys(labels):
        rows = np.flatnonzero(labels == label)
        first = table.iloc[rows[0]]
        phases = _phases(label, first["phases"])
        d = _distinct(float(p["diameter"]) for p in phases)
        rho = _distinct(float(p["density"]) for p in phases)
        mu = _distinct(float(p["friction"]) for p in phases)
        if len(d) == 1:
            family = ("monodisperse" if len(rho) == len(mu) == 1 else
                      "density_mixture" if len(mu) == 1 else "friction_mixture")
        else:
            family = "size_mixture" if len(mu) == 1 else "other"
        total = sum(float(p["fraction"]) for p in phases)
        out.append(SweepInfo(
            label=label, family=family, diameters=tuple(d), densities=tuple(rho),
            frictions=tuple(mu), fractions=tuple(float(p["fraction"]) / total for p in phases),
            phase_frictions=tuple(float(p["friction"]) for p in phases),
            D43=float(first["D43"]), rho_s=float(first["rho_s"]), mu_p=float(first["mu_p"]),
            delta=float(first["delta"]), S=float(first["S"]), rows=rows))
    return out


def reference_values(sweeps: list[SweepInfo]) -> tuple[float | None, float | None]:
    """(reference friction, reference density): the friction shared by the most monodisperse
    sweeps (ties: the paper's 0.53 if among them, else the lowest), then the density shared by
    the most monodisperse sweeps at that friction. (None, None) without monodisperse sweeps."""
    mono = [s for s in sweeps if s.family == "monodisperse"]
    if not mono:
        return None, None
    counts = Counter(round(s.friction, 9) for s in mono)
    top = max(counts.values())
    tied = sorted(k for k, v in counts.items() if v == top)
    mu_ref = next((k for k in tied if abs(k - PREFERRED_FRICTION) < 1e-9), tied[0])
    at_ref = [s for s in mono if abs(s.friction - mu_ref) < 1e-9]
    dens = Counter(round(s.density, 6) for s in at_ref)
    top = max(dens.values())
    rho_ref = min(k for k, v in dens.items() if v == top)
    return float(mu_ref), float(rho_ref)

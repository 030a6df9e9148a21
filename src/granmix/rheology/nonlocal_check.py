"""Non-locality check of a gravity bed: the shear rate the local mu(I) law predicts at each bin
against the one measured (docs/collapse.md#non-locality).

The local law mu(I) = mu1 + (mu2 - mu1) / (1 + I0 / I) (paper eq. 8), as fitted by
``granmix fit`` (``fit.json``: ``mu1``, ``mu2``, ``I0`` and the ``mu_column`` it was fitted on),
inverted at each bin's measured stress ratio:

    I_loc = I0 (mu - mu1) / (mu2 - mu),       mu1 < mu < mu2,
    gammadot_loc = I_loc sqrt(P / rho_s) / D43          [1/s]

with the bin's own pressure P = tr(sigma)/3. Below the yield ratio (mu <= mu1) the local law
predicts no flow (gammadot_loc = 0); at or above mu2 it has no solution (NaN, counted). A bed
that follows the local rheology shows gammadot = gammadot_loc; creep where mu < mu1 (flow
the local law forbids) is the non-local effect the paper's gravity geometry shows.
"""

from __future__ import annotations

import math

import numpy as np

from granmix.core.errors import InputError
from granmix.rheology.model import I_of_mu

MU_LAW = ("mu1", "mu2", "I0")


def law_of_fit(fit: dict) -> dict:
    """(mu1, mu2, I0) and mu_column of a ``fit.json`` dict; one clear line when missing."""
    out = {}
    for name in MU_LAW:
        entry = fit.get(name)
        value = entry.get("value") if isinstance(entry, dict) else None
        if value is None or not math.isfinite(float(value)) or not float(value) > 0:
            raise InputError(f"fit.json {name}", value,
                             "a fitted value > 0 (granmix fit of a simple-shear sweep)")
        out[name] = float(value)
    if not out["mu2"] > out["mu1"]:
        raise InputError("fit.json mu2", out["mu2"], f"> mu1 = {out['mu1']}")
    out["mu_column"] = str(fit.get("mu_column") or "mu")
    return out


def inertial_number_of_mu(mu, mu1: float, mu2: float, I0: float) -> np.ndarray:
    """I of mu by the inverted mu(I) law (:func:`granmix.rheology.model.I_of_mu`): 0 for
    mu <= mu1, NaN for mu >= mu2 (no local solution) or mu NaN."""
    I = I_of_mu(mu, mu1, mu2, I0)
    return np.where(np.isinf(I), np.nan, I)


def local_prediction(local: dict, law: dict, *, D43: float, rho_s: float) -> dict:
    """Measured and locally predicted shear rate per bin of a gravity or slope run.

    Parameters
    ----------
    local : dict
        ``summary["local"]`` of ``granmix cg``: ``y`` [m] and per-bin ``{"value", "stderr"}``
        of ``gammadot`` [1/s], ``P`` [Pa] and the law's stress ratio column.
    law : dict
        :func:`law_of_fit` output.
    D43 : float
        [m]. rho_s : float [kg/m^3].

    Returns
    -------
    dict of arrays: ``y``, ``gammadot`` (|measured|) and ``gammadot_stderr``, ``mu``,
    ``I_local``, ``gammadot_local``; and counts ``below_yield`` (mu <= mu1),
    ``no_solution`` (mu >= mu2).
    """
    if not D43 > 0 or not rho_s > 0:
        raise InputError("D43, rho_s", (D43, rho_s), "> 0 (SI units)")
    column = law["mu_column"]

    def values(key, part="value"):
        entry = local.get(key)
        if not isinstance(entry, dict):
            raise InputError(f"summary local.{key}", None,
                             "per-bin values (granmix cg of a gravity or slope run)")
        return np.array([math.nan if v is None else v for v in entry.get(part) or []], float)

    y = np.asarray(local.get("y") or [], float)
    mu, P = values(column), values("P")
    rate, rate_err = np.abs(values("gammadot")), values("gammadot", "stderr")
    I_loc = inertial_number_of_mu(mu, law["mu1"], law["mu2"], law["I0"])
    with np.errstate(invalid="ignore"):
        rate_loc = I_loc * np.sqrt(np.where(P > 0, P, np.nan) / rho_s) / D43
    return {"y": y, "gammadot": rate, "gammadot_stderr": rate_err, "mu": mu, "P": P,
            "I_local": I_loc, "gammadot_local": rate_loc, "mu_column": column,
            "below_yield": int(np.sum(mu <= law["mu1"])),
            "no_solution": int(np.sum(mu >= law["mu2"]))}

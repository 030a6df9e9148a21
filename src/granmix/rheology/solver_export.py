"""The fitted laws of a ``fit.json`` in a form a continuum solver reads (docs/batch.md,
"export-rheology"): each law with its equation, its parameters (value, 95 % interval, unit,
whether the data determine it), the definition of I and the range of I the fit covers.

JSON (``format = "granmix-rheology"``, ``version = 1``)::

    {"format": "granmix-rheology", "version": 1, "source": "fit.json",
     "inertial_number": {"definition": "I = gammadot * d / sqrt(P / rho_s)", ...},
     "valid_I_range": [I_min, I_max],
     "laws": {"mu_of_I": {"equation": ..., "quantity": ..., "parameters":
                           {"mu1": {"value", "ci95_low", "ci95_high", "unit",
                                    "determined"}, ...}},
              "phi_of_I": {...}},
     "not_determined": [...], "excluded_runs": [...], "notes": [...]}

CSV: one row per parameter, columns :data:`CSV_COLUMNS`. A law that was not fitted is absent
(JSON) or has no rows (CSV); ``notes`` says why.
"""

from __future__ import annotations

import csv
import io

from granmix.core.errors import InputError

FORMAT = "granmix-rheology"
VERSION = 1
CSV_COLUMNS = ("law", "parameter", "value", "ci95_low", "ci95_high", "unit", "determined",
               "equation")
#: law key -> (equation, fitted quantity, parameters)
LAWS = {
    "mu_of_I": ("mu(I) = mu1 + (mu2 - mu1) / (1 + I0 / I)",
                "stress ratio mu = |sigma_D| / P [-] (paper eq. 8)", ("mu1", "mu2", "I0")),
    "phi_of_I": ("phi(I) = phic - a * I**gamma",
                 "solid fraction phi [-] (paper eq. 9)", ("phic", "a", "gamma")),
}
INERTIAL_NUMBER = {
    "definition": "I = gammadot * d / sqrt(P / rho_s)",
    "gammadot": "shear rate [1/s]",
    "d": "volume-weighted mean diameter D43 of the mixture [m]",
    "P": "pressure [Pa]",
    "rho_s": "solid density of the mixture [kg/m^3]",
}


def rheology_table(fit: dict, source: str = "fit.json") -> dict:
    """The solver-facing content of a fit.json dict (see the module docstring)."""
    if not isinstance(fit, dict) or not any(k in fit for k in ("mu1", "phic")):
        raise InputError("FIT.json", source, "a fit.json written by granmix fit")
    laws = {}
    for key, (equation, quantity, names) in LAWS.items():
        if any(fit.get(n) is None for n in names):
            continue
        params = {}
        for n in names:
            entry = fit[n]
            lo, hi = (entry.get("ci95") or [None, None])
            params[n] = {"value": entry["value"], "ci95_low": lo, "ci95_high": hi,
                         "unit": "-", "determined": bool(entry.get("determined", True))}
        laws[key] = {"equation": equation, "quantity": quantity, "parameters": params}
    return {"format": FORMAT, "version": VERSION, "source": source,
            "inertial_number": INERTIAL_NUMBER, "valid_I_range": fit.get("I_range"),
            "laws": laws, "not_determined": fit.get("not_determined", []),
            "excluded_runs": fit.get("excluded_runs", []), "notes": fit.get("notes", [])}


def rheology_csv(table: dict) -> str:
    """:func:`rheology_table` as CSV text, one row per parameter."""
    buf = io.StringIO()
    writer = csv.writer(buf, lineterminator="\n")
    writer.writerow(CSV_COLUMNS)
    for law, entry in table["laws"].items():
        for name, p in entry["parameters"].items():
            writer.writerow([law, name, repr(float(p["value"])),
                             "" if p["ci95_low"] is None else repr(float(p["ci95_low"])),
                             "" if p["ci95_high"] is None else repr(float(p["ci95_high"])),
                             p["unit"], str(p["determined"]).lower(), entry["equation"]])
    return buf.getvalue()

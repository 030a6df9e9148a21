"""The calibration file: a :class:`~granmix.rheology.calibration.Calibration` as versioned TOML.

Schema (``schema_version = 1``) in docs/calibration.md. :func:`calibration_document` builds the
document, :func:`write_calibration` writes it atomically, :func:`load_laws` reads one back as
:class:`granmix.rheology.model.Laws` for ``predict``, refusing a malformed or wrong-version
file with one :class:`InputError` that names the field.
"""

from __future__ import annotations

import math
import tomllib
from datetime import UTC, datetime
from pathlib import Path

import numpy as np
import tomli_w

from granmix import __version__
from granmix.core.errors import InputError
from granmix.rheology.calibration import LAW_ORDER, SCALING_P, Calibration, unused_sweeps
from granmix.rheology.calibration_laws import MU_FORMS, PHI_FORMS
from granmix.rheology.fits import CI_LEVEL
from granmix.rheology.model import PARAM_NAMES, FrictionLaw, Laws, RheologyParams
from granmix.snapshots.atomic import atomic_write_bytes

SCHEMA_VERSION = 1
KIND = "granmix calibration"
SIZE_NAMES = tuple(f"{k}_{'C' if k in ('mu1', 'mu2', 'I0') else 'D'}{i}"
                   for k in PARAM_NAMES for i in (1, 2, 3))
CUBIC_KEYS = tuple(f"{law}_{c}" for law in ("kim_kamrin", "modified")
                   for c in ("c3", "c2", "c1", "c0"))


def _clean(obj):
    """TOML-ready: no None (dropped), numpy scalars as Python, tuples as lists."""
    if isinstance(obj, dict):
        return {str(k): _clean(v) for k, v in obj.items() if v is not None}
    if isinstance(obj, list | tuple):
        return [_clean(v) for v in obj if v is not None]
    if isinstance(obj, np.integer):
        return int(obj)
    if isinstance(obj, float | np.floating):
        return float(obj)
    return obj


def _law_section(result) -> dict:
    out = {"status": result.status, "equations": result.equations,
           "sweeps": list(result.sweeps)}
    if result.missing:
        out["missing"] = result.missing
    if result.warnings():
        out["warnings"] = result.warnings()
    if result.fits:
        out["coefficients"] = result.coefficients()
        out["quality"] = {k: f.quality() for k, f in result.fits.items()}
    if result.tests:
        out["tests"] = result.tests
    if result.per_sweep:
        out["residuals"] = result.per_sweep
    return out


def calibration_document(cal: Calibration, campaign: str = "") -> dict:
    """The whole file as a dict (docs/calibration.md, "Calibration file")."""
    doc = {
        "schema_version": SCHEMA_VERSION, "kind": KIND, "granmix_version": __version__,
        "created": datetime.now(UTC).strftime("%Y-%m-%dT%H:%M:%SZ"), "campaign": campaign,
        "ci_level": CI_LEVEL, "psd_weighting": "number", "scaling_exponent": SCALING_P,
        "reference_friction": cal.reference_friction,
        "reference_density": cal.reference_density, "n_runs": cal.n_runs,
        "n_points": cal.n_points,
        "unused_sweeps": unused_sweeps(cal), "dropped_runs": cal.dropped_runs,
        "unsteady_runs": cal.unsteady_runs,
        "sweeps": {s.label: {"family": s.family, "n_points": int(s.rows.size), "D43": s.D43,
                             "rho_s": s.rho_s, "mu_p": s.mu_p, "delta": s.delta, "S": s.S}
                   for s in cal.sweeps},
    }
    for law in LAW_ORDER:
        doc[law] = _law_section(cal[law])
    return _clean(doc)


def write_calibration(cal: Calibration, path, campaign: str = "") -> Path:
    """Write the calibration file atomically; returns its path."""
    path = Path(path)
    atomic_write_bytes(path, tomli_w.dumps(calibration_document(cal, campaign)).encode())
    return path


# ------------------------------------------------------------------ reading
def _get(doc: dict, dotted: str, where: str):
    node = doc
    for part in dotted.split("."):
        if not isinstance(node, dict) or part not in node:
            raise InputError(f"{where}: {dotted}", "missing", "present (docs/calibration.md)")
        node = node[part]
    return node


def _number(doc: dict, dotted: str, where: str) -> float:
    v = _get(doc, dotted, where)
    if isinstance(v, bool) or not isinstance(v, int | float) or not math.isfinite(v):
        raise InputError(f"{where}: {dotted}", v, "a finite number")
    return float(v)


def _values(doc, law: str, names, where: str) -> dict[str, float]:
    return {k: _number(doc, f"{law}.coefficients.{k}.value", where) for k in names}


def _status(doc, law: str, where: str) -> str:
    status = _get(doc, f"{law}.status", where)
    allowed = ("calibrated", "tested", "missing", "failed")
    if status not in allowed:
        raise InputError(f"{where}: {law}.status", status, " or ".join(allowed))
    return status


def read_document(path) -> dict:
    """The parsed TOML of a calibration file, schema version and kind checked."""
    path = Path(path)
    where = str(path)
    try:
        doc = tomllib.loads(path.read_text())
    except OSError as exc:
        raise InputError("--coefficients", where, f"a readable file ({exc.strerror})") from None
    except (tomllib.TOMLDecodeError, UnicodeDecodeError) as exc:
        raise InputError(f"{where}", "not TOML", f"a calibration TOML file ({exc})") from None
    version = doc.get("schema_version")
    if version != SCHEMA_VERSION:
        raise InputError(f"{where}: schema_version", version,
                         f"{SCHEMA_VERSION} (the calibration schema this granmix reads)")
    if doc.get("kind") != KIND:
        raise InputError(f"{where}: kind", doc.get("kind"), repr(KIND))
    return doc


def load_laws(path) -> Laws:
    """The laws of a calibration file, for ``predict(..., laws=...)``.

    A law whose status is not ``calibrated`` becomes None (a prediction that needs it is
    refused); malformed fields raise :class:`InputError` naming the field.
    """
    doc = read_document(path)
    where = str(path)
    if _status(doc, "monodisperse", where) != "calibrated":
        raise InputError(f"{where}: monodisperse.status", doc["monodisperse"]["status"],
                         "'calibrated' (predict needs the monodisperse law)")
    mono = RheologyParams(**_values(doc, "monodisperse", PARAM_NAMES, where))
    ref = _number(doc, "reference_friction", where)
    friction = None
    if _status(doc, "friction_law", where) == "calibrated":
        v = _values(doc, "friction_law", MU_FORMS + PHI_FORMS, where)
        friction = FrictionLaw(
            mu1=tuple(v[k] for k in MU_FORMS[:3]), mu2=v["mu2"],
            I0=tuple(v[k] for k in MU_FORMS[4:]), phic=tuple(v[k] for k in PHI_FORMS[:3]),
            a=v["a"], gamma=tuple(v[k] for k in PHI_FORMS[4:]))
    corrections = None
    if _status(doc, "size_corrections", where) == "calibrated":
        v = _values(doc, "size_corrections", SIZE_NAMES, where)
        corrections = {k: tuple(v[n] for n in SIZE_NAMES if n.startswith(k + "_"))
                       for k in PARAM_NAMES}
    cubics = {"kim_kamrin_cubic": None, "modified_cubic": None}
    if _status(doc, "scaling", where) == "calibrated":
        v = _values(doc, "scaling", CUBIC_KEYS, where)
        for law in ("kim_kamrin", "modified"):
            cubics[f"{law}_cubic"] = tuple(v[f"{law}_{c}"] for c in ("c3", "c2", "c1", "c0"))
    return Laws(monodisperse=mono, friction=friction, size_corrections=corrections,
                reference_friction=ref, scaling_exponent=_number(doc, "scaling_exponent", where),
                source=f"calibration {Path(path).name}", **cubics)

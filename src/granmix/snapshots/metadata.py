"""Run metadata stored on a snapshot file's root: what it must contain, and a builder."""

from __future__ import annotations

import json
import math

import numpy as np

from granmix.core.errors import InputError
from granmix.materials import Mixture

GEOMETRIES = ("plane_shear", "lees_edwards")
REQUIRED_ATTRS = ("D43", "rho_s", "geometry", "gravity")
RESERVED_ATTRS = ("format", "schema_version", "granmix_version")


def run_attrs(mixture: Mixture, geometry: str, gravity, config: dict | None = None,
              **extra) -> dict:
    """Root attributes for a run of ``mixture``: D43 [m], rho_s [kg/m^3], mu_p, delta and S
    (number-weighted PSD, docs/model.md), geometry, gravity (3,) [m/s^2], the config dict
    and any extra scalars (e.g. ``P=2000.0``, ``seed=7``)."""
    stats = mixture.summary()
    attrs = {"D43": stats["D43"], "rho_s": stats["rho_s"], "mu_p": stats["mu_p"],
             "delta": stats["delta"], "S": stats["S"], "geometry": geometry,
             "gravity": gravity, "config": {} if config is None else config}
    attrs.update(extra)
    validate_run_attrs(attrs)  # refuse bad values now, not at the first snapshot
    return attrs


def validate_run_attrs(attrs: dict) -> dict:
    """Check and normalise run metadata; returns the dict to store as root attributes.

    Required: ``D43`` [m] > 0, ``rho_s`` [kg/m^3] > 0, ``geometry`` in :data:`GEOMETRIES`,
    ``gravity`` (3,) finite [m/s^2]. ``config`` (optional) is any JSON-able dict, stored as
    JSON text. Other keys must be numbers, strings, booleans or numeric arrays.
    """
    if not isinstance(attrs, dict):
        raise InputError("snapshot attrs", type(attrs).__name__, "a dict of run metadata")
    missing = [k for k in REQUIRED_ATTRS if k not in attrs]
    if missing:
        raise InputError("snapshot attrs", sorted(attrs), f"keys including {list(REQUIRED_ATTRS)}"
                         f" (missing {missing})")
    out = {}
    for key in ("D43", "rho_s"):
        v = attrs[key]
        if isinstance(v, bool) or not isinstance(v, (int, float, np.number)) \
                or not (math.isfinite(float(v)) and float(v) > 0):
            raise InputError(f"snapshot attrs.{key}", v, "a finite number > 0 (SI units)")
        out[key] = float(v)
    if attrs["geometry"] not in GEOMETRIES:
        raise InputError("snapshot attrs.geometry", attrs["geometry"], f"one of {GEOMETRIES}")
    out["geometry"] = str(attrs["geometry"])
    try:
        g = np.asarray(attrs["gravity"], dtype=np.float64)
    except (TypeError, ValueError):
        g = np.full(1, np.nan)
    if g.shape != (3,) or not np.all(np.isfinite(g)):
        raise InputError("snapshot attrs.gravity", attrs["gravity"], "3 finite numbers [m/s^2]")
    out["gravity"] = g
    config = attrs.get("config", {})
    try:
        out["config"] = json.dumps(config, sort_keys=True, allow_nan=False)
    except (TypeError, ValueError) as exc:
        raise InputError("snapshot attrs.config", type(config).__name__,
                         f"a JSON-able dict ({exc})") from None
    for key, v in attrs.items():
        if key in out or key == "config":
            continue
        if key in RESERVED_ATTRS:
            raise InputError(f"snapshot attrs.{key}", v, "not set by the caller (reserved)")
        arr = np.asarray(v)
        if arr.dtype.kind not in "biufU" and not isinstance(v, str):
            raise InputError(f"snapshot attrs.{key}", v, "a number, string, bool or numeric array"
                             " (put structured metadata in 'config')")
        out[key] = v
    return out



"""``granmix predict``: the paper's closed-form mu(I) and phi(I) for any mixture."""

from __future__ import annotations

import json
import re
from pathlib import Path

import typer
from rich.console import Console
from rich.table import Table

from granmix.cli.app import app, err_console
from granmix.config.mixture import load_mixture_toml
from granmix.core.errors import InputError
from granmix.materials import Mixture, Phase
from granmix.rheology.model import predict as model_predict

_KEYS = {
    "d": "diameter", "diameter": "diameter",
    "rho": "density", "density": "density",
    "mu": "friction", "mu_p": "friction", "friction": "friction",
    "e": "restitution", "restitution": "restitution",
    "frac": "fraction", "fraction": "fraction", "eps": "fraction",
    "name": "name",
}
_LENGTH_UNITS = {"m": 1.0, "cm": 1e-2, "mm": 1e-3, "um": 1e-6, "µm": 1e-6}
_NUMBER_UNIT = re.compile(r"^\s*([-+0-9.eE]+|nan|inf)\s*([a-zµ]*)\s*$", re.IGNORECASE)


def parse_phase(spec: str, index: int) -> tuple[Phase, float]:
    """Parse ``d=5mm,rho=1050,mu=0.53,e=0.6,frac=0.5`` into (Phase, fraction).

    Diameters need a unit (m, cm, mm, um): a bare ``d=5`` is refused rather than guessed;
    other values are SI.
    """
    fields: dict[str, object] = {}
    for item in filter(None, (s.strip() for s in spec.split(","))):
        key, sep, raw = item.partition("=")
        key = key.strip().lower()
        if not sep or key not in _KEYS:
            raise InputError(f"--phase[{index}]", item,
                             "key=value with key in d, rho, mu, e, frac, name")
        name = _KEYS[key]
        if name == "name":
            fields[name] = raw.strip()
            continue
        m = _NUMBER_UNIT.match(raw)
        if not m:
            raise InputError(f"--phase[{index}].{name}", raw, "a number (diameter with a unit)")
        value, unit = float(m.group(1)), m.group(2).lower()
        if name == "diameter":
            if unit not in _LENGTH_UNITS:
                raise InputError(f"--phase[{index}].diameter", raw,
                                 "a length with its unit: m, cm, mm or um (e.g. d=5mm)")
            value *= _LENGTH_UNITS[unit]
        elif unit:
            raise InputError(f"--phase[{index}].{name}", raw, "a plain number (SI units)")
        fields[name] = value
    fraction = fields.pop("fraction", 1.0)
    label = str(fields.pop("name", "")) or str(index)
    try:
        phase = Phase(name=label, **fields)
    except InputError as exc:
        raise InputError(exc.field.replace(f"phase[{label}]", f"--phase[{index}]"), exc.value,
                         exc.allowed) from None
    return phase, fraction


def parse_numbers(option: str, values: list[str]) -> list[float]:
    """Floats from an option's values, each of which may be a comma list ("1e-3,0.01")."""
    numbers = []
    for item in (v for value in values for v in value.split(",")):
        try:
            numbers.append(float(item))
        except ValueError:
            raise InputError(option, item, "numbers (several after one flag, or a comma "
                                           "list)") from None
    return numbers


@app.command()
def predict(
    phase: list[str] = typer.Option(None, "--phase", "-p",
                                    help="A phase: d=5mm,rho=1050,mu=0.53,e=0.6,frac=0.5 "
                                         "(repeat for each phase)."),
    mixture: Path = typer.Option(None, "--mixture", "-m", help="A mixture TOML file."),
    I: list[str] = typer.Option(["1e-3", "1e-2", "0.1", "1.0"], "--I",
                                help="Inertial numbers: several after one flag (--I 1e-3 0.01), "
                                     "a comma list (--I 1e-3,0.01) or the flag repeated."),
    normalise: bool = typer.Option(False, "--normalise",
                                   help="Rescale fractions to sum to 1."),
    phase_law: str = typer.Option("auto", help="Per-phase coefficients: auto, friction or "
                                               "monodisperse (see granmix.rheology.model)."),
    psd_weighting: str = typer.Option("number", help="Weighting of delta and S: number or "
                                                     "volume."),
    as_json: bool = typer.Option(False, "--json", help="Print one JSON object."),
    coefficients: Path = typer.Option(None, "--coefficients", "-c",
                                      help="A calibration file (granmix calibrate) instead of "
                                           "the paper's coefficients."),
):
    """Predict mu(I) and phi(I) of a mixture with the paper's closed-form laws."""
    if bool(phase) == (mixture is not None):
        raise InputError("--phase/--mixture", "both" if phase else "neither",
                         "either --phase options or --mixture FILE, not both")
    if mixture is not None:
        cfg, mix = load_mixture_toml(mixture)
        psd_weighting = cfg.psd_weighting if psd_weighting == "number" else psd_weighting
    else:
        parsed = [parse_phase(s, k) for k, s in enumerate(phase)]
        phases, fractions = [p for p, _ in parsed], [f for _, f in parsed]
        mix = (Mixture.normalised(phases, fractions) if normalise
               else Mixture(tuple(phases), tuple(fractions)))
    laws = _calibrated_laws(coefficients)
    if laws is not None and psd_weighting != "number":
        # A calibration's size corrections were fitted with number-weighted delta and S
        # (its file says psd_weighting = "number"): other moments would misuse them.
        raise InputError("--psd-weighting", psd_weighting,
                         "number with --coefficients (the weighting the calibration was fitted "
                         "with)")
    result = model_predict(mix, parse_numbers("--I", I), phase_law=phase_law,
                           psd_weighting=psd_weighting, laws=laws)
    for note in result.warnings:
        err_console.print(f"warning: {note}", markup=False)
    if as_json:
        out = result.as_dict()
        if laws is not None:
            out["coefficients"] = str(coefficients)
        typer.echo(json.dumps(out))
        return
    if laws is not None:
        typer.echo(f"coefficients: {coefficients} (calibration, not the paper's)")
    _print_table(result)


def _calibrated_laws(path: Path | None):
    """The laws of a calibration file, or None for the paper's (the default)."""
    if path is None:
        return None
    from granmix.rheology.calibration_file import load_laws

    return load_laws(path)


def _print_table(result) -> None:
    console = Console(highlight=False, soft_wrap=True)
    m = result.mixture
    console.print(f"mixture: D43 = {m['D43'] * 1e3:.4g} mm, rho_s = {m['rho_s']:.5g} kg/m^3, "
                  f"mu_p = {m['mu_p']:.4g}, delta = {m['delta']:.4g}, S = {m['S']:.4g}")
    p = result.params
    console.print(f"params:  mu1 = {p.mu1:.4f}, mu2 = {p.mu2:.4f}, I0 = {p.I0:.4f}, "
                  f"phic = {p.phic:.4f}, a = {p.a:.4f}, gamma = {p.gamma:.4f}")
    table = Table("I", "mu", "phi", title="closed-form rheology (Breard, Fullard & Dufek)")
    for i, mu, phi in zip(result.I, result.mu, result.phi, strict=True):
        table.add_row(f"{i:.4g}", f"{mu:.4f}", f"{phi:.4f}")
    console.print(table)

"""``granmix flow slope|plane``: steady 1-D continuum flows with a local mu(I)-phi(I) rheology."""

from __future__ import annotations

import json
from pathlib import Path

import typer

from granmix.cli.app import app
from granmix.core.errors import InputError

flow_app = typer.Typer(help="Steady 1-D continuum flows with a local mu(I)-phi(I) rheology "
                            "(docs/continuum.md).", no_args_is_help=True)
app.add_typer(flow_app, name="flow")

PHASE_HELP = "A phase: d=5mm,rho=1050,mu=0.53,e=0.6,frac=0.5 (repeat for each phase)."


def _mixture(phase, mixture, fit):
    """The mixture from --phase / --mixture, else the sweep beside --fit (its sweep.json)."""
    from granmix.config.mixture import MixtureConfig, load_mixture_toml
    from granmix.materials import Mixture

    if fit is not None and not fit.is_file():
        raise InputError("--fit", str(fit), "an existing fit.json (written by granmix fit)")
    if phase and mixture is not None:
        raise InputError("--phase/--mixture", None, "either --phase options or --mixture FILE")
    if mixture is not None:
        return load_mixture_toml(mixture)[1]
    if phase:
        from granmix.cli.predict import parse_phase

        parsed = [parse_phase(s, k) for k, s in enumerate(phase)]
        return Mixture(tuple(p for p, _ in parsed), tuple(f for _, f in parsed))
    if fit is not None and (fit.parent / "sweep.json").exists():
        data = json.loads((fit.parent / "sweep.json").read_text())
        return MixtureConfig.model_validate(data["mixture"]).to_mixture(fit.parent)
    if fit is not None:
        raise InputError("--fit", str(fit), "a fit.json inside its sweep folder (sweep.json "
                                            "names the mixture), or give --phase / --mixture")
    return Mixture.monodisperse()


def _law(phase, mixture, fit, coefficients, phi):
    from granmix.continuum import from_calibration, from_fit, from_mixture

    if fit is not None and coefficients is not None:
        raise InputError("--fit/--coefficients", None, "at most one source of the laws")
    mix = _mixture(phase, mixture, fit)
    if fit is not None:
        law = from_fit(fit, mix)
    elif coefficients is not None:
        law = from_calibration(coefficients, mix)
    else:
        law = from_mixture(mix)
    return law.with_constant_phi(phi)


def _finish(profile, out: Path | None, as_json: bool) -> None:
    from granmix.cg.pipeline import write_netcdf

    if out is not None:
        write_netcdf(profile.to_dataset(), out)
    s = profile.summary()
    if as_json:
        typer.echo(json.dumps(s))
        return
    p = profile.rheology.params
    typer.echo(f"laws: {profile.rheology.source}: mu1 = {p.mu1:.4f}, mu2 = {p.mu2:.4f}, "
               f"I0 = {p.I0:.4f}, phic = {p.phic:.4f}, a = {p.a:.4f}, gamma = {p.gamma:.4f}; "
               f"D43 = {profile.rheology.d * 1e3:.4g} mm, rho_s = {profile.rheology.rho_s:.5g}")
    typer.echo(f"flow rate Q = {s['flow_rate']:.6g} m^2/s per unit width "
               f"(mean velocity {s['mean_velocity']:.5g} m/s, top {s['top_velocity']:.5g} m/s)")
    typer.echo(f"I = {profile.I.min():.4g} .. {profile.I.max():.4g}, "
               f"phi = {profile.phi.min():.4f} .. {profile.phi.max():.4f}, "
               f"P = {s['P_top']:.5g} .. {s['P_bottom']:.5g} Pa")
    if out is not None:
        typer.echo(f"wrote {out}")


_OPTS = {
    "phase": typer.Option(None, "--phase", "-p", help=PHASE_HELP),
    "mixture": typer.Option(None, "--mixture", "-m", help="A mixture TOML file."),
    "fit": typer.Option(None, "--fit", help="Laws from a granmix fit output (fit.json)."),
    "coefficients": typer.Option(None, "--coefficients", help="Laws from a calibration file."),
    "phi": typer.Option(None, "--phi", help="A constant solid fraction instead of phi(I)."),
    "points": typer.Option(2001, "--points", help="Grid points across the bed."),
    "out": typer.Option(None, "--out", "-o", help="Write the profiles (netCDF)."),
    "as_json": typer.Option(False, "--json", help="Print the summary as one JSON object."),
}


@flow_app.command()
def slope(
    angle: float = typer.Option(..., "--angle", help="Slope angle theta [deg]."),
    height: float = typer.Option(..., "--height", help="Layer thickness H [D43]."),
    gravity: float = typer.Option(9.81, "--gravity", help="g [m/s^2]."),
    phase: list[str] = _OPTS["phase"], mixture: Path = _OPTS["mixture"],
    fit: Path = _OPTS["fit"], coefficients: Path = _OPTS["coefficients"],
    phi: float = _OPTS["phi"], points: int = _OPTS["points"], out: Path = _OPTS["out"],
    as_json: bool = _OPTS["as_json"],
):
    """A layer of thickness H down a rough slope (free surface): the Bagnold-type profile."""
    from granmix.continuum import slope_flow

    law = _law(phase, mixture, fit, coefficients, phi)
    _finish(slope_flow(law, height=height * law.d, angle_deg=angle, g=gravity,
                       n_points=points), out, as_json)


@flow_app.command()
def plane(
    pressure: float = typer.Option(2000.0, "--pressure", help="Normal stress on the top plate "
                                                              "P [Pa]."),
    speed: float = typer.Option(..., "--speed", help="Top-plate speed V [m/s]."),
    height: float = typer.Option(..., "--height", help="Gap between the plates H [D43]."),
    gravity: float = typer.Option(0.0, "--gravity", help="g [m/s^2] (0: simple shear)."),
    angle: float = typer.Option(0.0, "--angle", help="Tilt of gravity from -y towards the "
                                                     "flow [deg] (0: across the bed)."),
    phase: list[str] = _OPTS["phase"], mixture: Path = _OPTS["mixture"],
    fit: Path = _OPTS["fit"], coefficients: Path = _OPTS["coefficients"],
    phi: float = _OPTS["phi"], points: int = _OPTS["points"], out: Path = _OPTS["out"],
    as_json: bool = _OPTS["as_json"],
):
    """Plane shear between plates at pressure P, optionally with gravity."""
    from granmix.continuum import plane_shear

    law = _law(phase, mixture, fit, coefficients, phi)
    _finish(plane_shear(law, pressure=pressure, top_speed=speed, height=height * law.d,
                        g=gravity, angle_deg=angle, n_points=points), out, as_json)

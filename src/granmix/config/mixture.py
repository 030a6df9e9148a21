"""The mixture section of a config file (TOML), validated by pydantic.

Example (``granmix predict --mixture mix.toml``)::

    psd_weighting = "number"      # optional: "number" (default) or "volume"
    [[phase]]
    diameter_mm = 5.0             # [mm]
    density = 1050.0              # [kg/m^3]
    friction = 0.53               # mu_p [-]
    restitution = 0.6             # e [-]
    fraction = 0.5                # volume fraction eps_i [-]
    [[phase]]
    diameter_mm = 2.0
    fraction = 0.5

Instead of phases, ``diameter_file = "psd.txt"`` (one diameter per line, in metres) builds the
mixture from an explicit particle size distribution.
"""

from __future__ import annotations

import tomllib
from pathlib import Path
from typing import Literal

from pydantic import BaseModel, ConfigDict, Field, ValidationError, model_validator

from granmix.config.errors import format_validation_error
from granmix.core.errors import InputError
from granmix.materials import Mixture, Phase
from granmix.materials.phase import (
    DEFAULT_DENSITY,
    DEFAULT_FRICTION,
    DEFAULT_RESTITUTION,
)


class PhaseConfig(BaseModel):
    """One phase; diameter in mm as the key says (docs/cells.md#axes-and-units)."""

    model_config = ConfigDict(extra="forbid")

    name: str = ""
    diameter_mm: float = Field(5.0, gt=0, allow_inf_nan=False, description="diameter [mm]")
    density: float = Field(DEFAULT_DENSITY, gt=0, allow_inf_nan=False,
                           description="intrinsic density [kg/m^3]")
    friction: float = Field(DEFAULT_FRICTION, ge=0, allow_inf_nan=False,
                            description="particle friction mu_p [-]")
    restitution: float = Field(DEFAULT_RESTITUTION, gt=0, le=1,
                               description="normal restitution e [-]")
    fraction: float = Field(1.0, ge=0, le=1, description="volume fraction eps_i [-]")

    def to_phase(self) -> Phase:
        return Phase(self.diameter_mm * 1e-3, self.density, self.friction, self.restitution,
                     name=self.name)


class MixtureConfig(BaseModel):
    """A mixture by phases with volume fractions, or by an explicit diameter file."""

    model_config = ConfigDict(extra="forbid", populate_by_name=True)

    phases: list[PhaseConfig] = Field(default_factory=list, alias="phase")
    diameter_file: Path | None = None
    density: float = Field(DEFAULT_DENSITY, gt=0, allow_inf_nan=False,
                           description="density for diameter_file [kg/m^3]")
    friction: float = Field(DEFAULT_FRICTION, ge=0, allow_inf_nan=False,
                            description="mu_p for diameter_file [-]")
    normalise: bool = Field(False, description="rescale fractions to sum to 1")
    psd_weighting: Literal["number", "volume"] = "number"

    @model_validator(mode="after")
    def _one_source(self):
        if bool(self.phases) == (self.diameter_file is not None):
            raise ValueError("give either [[phase]] tables or diameter_file, not both or none")
        return self

    def to_mixture(self, base_dir: Path | None = None) -> Mixture:
        if self.diameter_file is not None:
            path = self.diameter_file
            if base_dir is not None and not path.is_absolute():
                path = base_dir / path
            return Mixture.from_diameter_file(path, density=self.density,
                                              friction=self.friction)
        phases = [p.to_phase() for p in self.phases]
        fractions = [p.fraction for p in self.phases]
        if self.normalise:
            return Mixture.normalised(phases, fractions)
        return Mixture(tuple(phases), tuple(fractions))


class ConfigFileError(InputError):
    """A config file that cannot be read or validated; carries one line per problem."""

    def __init__(self, path: Path, lines: list[str]):
        self.lines = lines
        Exception.__init__(self, "\n".join(lines))
        self.field, self.value, self.allowed = str(path), None, "a valid config"


def read_toml(path: Path) -> dict:
    """Read a TOML file, turning I/O and syntax errors into :class:`ConfigFileError`."""
    try:
        with open(path, "rb") as fh:
            return tomllib.load(fh)
    except OSError as exc:
        raise ConfigFileError(path, [f"{path}: cannot read ({exc.strerror})"]) from None
    except tomllib.TOMLDecodeError as exc:
        raise ConfigFileError(path, [f"{path}: not valid TOML ({exc})"]) from None
    except UnicodeDecodeError as exc:  # a binary file (TOML is UTF-8 text)
        raise ConfigFileError(path, [f"{path}: not a text file, so not a TOML config (byte "
                                     f"{exc.start} is not UTF-8)"]) from None


def load_mixture_toml(path: str | Path) -> tuple[MixtureConfig, Mixture]:
    """Read and validate a mixture TOML file; errors name the file and each bad field."""
    path = Path(path)
    data = read_toml(path)
    data = data.get("mixture", data)  # a run config nests the mixture under [mixture]
    try:
        cfg = MixtureConfig.model_validate(data)
    except ValidationError as exc:
        raise ConfigFileError(path, format_validation_error(exc, str(path))) from None
    return cfg, cfg.to_mixture(path.parent)

"""Configuration: TOML files validated by pydantic, turned into the specs of every layer."""

from granmix.config.errors import format_validation_error
from granmix.config.mixture import MixtureConfig, PhaseConfig, load_mixture_toml

__all__ = ["MixtureConfig", "PhaseConfig", "format_validation_error", "load_mixture_toml"]

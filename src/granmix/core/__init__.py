"""Types shared by every layer: the Frame that crosses from engine to analysis, and errors.

This package imports nothing from the rest of granmix.
"""

from granmix.core.errors import GranmixError, InputError, InstabilityError
from granmix.core.frame import Box, Contacts, Frame, Particles

__all__ = [
    "Box",
    "Contacts",
    "Frame",
    "GranmixError",
    "InputError",
    "InstabilityError",
    "Particles",
]

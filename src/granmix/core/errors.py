"""Errors that granmix raises on purpose.

Every error a user can cause by input is an :class:`InputError` that names the field, the value
and the allowed range, so that the CLI can print it as one line without a traceback.
"""

from __future__ import annotations


class GranmixError(Exception):
    """Base class of the errors granmix raises on purpose (the CLI prints them as one line)."""

    def __reduce__(self):
        # A pool worker's error travels to its parent pickled. The default rebuilds it by
        # calling __init__ with the message alone, which subclasses with other arguments
        # (InputError's field, value, allowed) refuse: the unpickling fails and the whole pool
        # is reported broken. Rebuild from the message and the attributes instead.
        return (_rebuilt_error, (type(self), self.args, dict(self.__dict__)))


def _rebuilt_error(cls, args, state):
    """An error of class ``cls`` with its ``args`` and attributes, without calling __init__."""
    error = cls.__new__(cls, *args)
    error.args = args
    error.__dict__.update(state)
    return error


class InputError(GranmixError, ValueError):
    """Bad user input: names the field, the value given and what is allowed.

    Parameters
    ----------
    field : str
        Dotted name of the offending field (``"phase[1].diameter"``).
    value : object
        The value that was given.
    allowed : str
        The allowed range or set, in words (``"> 0 m"``, ``"(0, 1]"``).
    """

    def __init__(self, field: str, value: object, allowed: str):
        self.field = field
        self.value = value
        self.allowed = allowed
        super().__init__(f"{field}: got {value!r}, allowed {allowed}")


class InstabilityError(GranmixError, RuntimeError):
    """A simulation became unstable (NaN, runaway overlap); the message carries the diagnosis."""

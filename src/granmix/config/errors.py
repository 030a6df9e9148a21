"""Turn pydantic validation errors into one clear line per problem."""

from __future__ import annotations

from pydantic import ValidationError


def format_validation_error(exc: ValidationError, source: str = "config") -> list[str]:
    """One line per problem: ``<source>: <field.path>: <message> (got <value>)``."""
    lines = []
    for err in exc.errors():
        loc = ".".join(str(p) for p in err.get("loc", ())) or "<root>"
        msg = err.get("msg", "invalid")
        got = err.get("input", None)
        got_s = "" if isinstance(got, dict) else f" (got {got!r})"
        lines.append(f"{source}: {loc}: {msg}{got_s}")
    return lines

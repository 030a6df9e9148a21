"""Turn pydantic validation errors into one clear line per problem."""

from __future__ import annotations

import typing

from pydantic import BaseModel, ValidationError


def _field_description(model: type[BaseModel] | None, loc: tuple) -> str | None:
    """Walk ``loc`` through nested models and return the field's description (unit, meaning)."""
    desc = None
    for part in loc:
        if model is None or not isinstance(part, str):
            continue
        fields = model.model_fields
        info = fields.get(part) or next((f for f in fields.values() if f.alias == part), None)
        if info is None:
            return None
        desc = info.description
        model = _nested_model(info.annotation)
    return desc


def _nested_model(annotation) -> type[BaseModel] | None:
    candidates = [annotation, *typing.get_args(annotation)]
    for c in candidates:
        for cc in [c, *typing.get_args(c)]:
            if isinstance(cc, type) and issubclass(cc, BaseModel):
                return cc
    return None


def format_validation_error(exc: ValidationError, source: str = "config",
                            model: type[BaseModel] | None = None) -> list[str]:
    """One line per problem: ``<source>: <field.path>: <message> (got <value>) [meaning]``."""
    lines = []
    for err in exc.errors():
        loc = tuple(err.get("loc", ()))
        where = ".".join(str(p) for p in loc) or "<root>"
        msg = err.get("msg", "invalid")
        got = err.get("input", None)
        got_s = "" if isinstance(got, dict) else f" (got {got!r})"
        desc = _field_description(model, loc) if model is not None else None
        desc_s = f"; field is {desc}" if desc else ""
        lines.append(f"{source}: {where}: {msg}{got_s}{desc_s}")
    return lines

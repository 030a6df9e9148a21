"""The ``granmix`` command: sub-commands are registered here; errors become one line."""

from __future__ import annotations

import sys

import typer
from pydantic import ValidationError
from rich.console import Console

from granmix import __version__
from granmix.config.errors import format_validation_error
from granmix.core.errors import GranmixError

app = typer.Typer(
    name="granmix",
    help="Rheology of granular mixtures: DEM shear cells, coarse graining, mu(I) fits, the "
         "paper's closed-form mixture model.",
    no_args_is_help=True,
    pretty_exceptions_enable=False,
    add_completion=False,
)
err_console = Console(stderr=True, highlight=False, soft_wrap=True)


def _version_callback(value: bool):
    if value:
        typer.echo(f"granmix {__version__}")
        raise typer.Exit()


@app.callback()
def _root(
    version: bool = typer.Option(False, "--version", callback=_version_callback, is_eager=True,
                                 help="Print the version and exit."),
):
    """granmix command line."""


def _register():
    # Sub-command modules register themselves on ``app`` when imported.
    import granmix.cli.calibrate  # noqa: F401
    import granmix.cli.campaign  # noqa: F401
    from granmix.cli import (  # noqa: F401
        analysis,
        bench,
        export,
        flow,
        predict,
        report,
        run,
        sweep,
    )


# Options that take several values after one flag (``--I 1e-3 1e-2 0.1``). Click options
# take one value each, so the values are spread over repeated flags before parsing.
MULTI_VALUE_OPTIONS = frozenset({"--I"})


def _is_value(token: str) -> bool:
    if not token.startswith("-"):
        return True
    try:  # a negative number is a value (refused later by its range, with a clear line)
        float(token)
    except ValueError:
        return False
    return True


def spread_multi_value_options(argv: list[str]) -> list[str]:
    """``--I a b c`` -> ``--I a --I b --I c`` for the options in MULTI_VALUE_OPTIONS."""
    out, flag, taken = [], None, 0
    for token in argv:
        if token in MULTI_VALUE_OPTIONS:
            flag, taken = token, 0
        elif flag is not None and _is_value(token):
            if taken:
                out.append(flag)
            taken += 1
        else:
            flag = None
        out.append(token)
    return out


def main(argv: list[str] | None = None) -> int:
    """Entry point: run the app; print expected errors as one line each, exit code 2."""
    _register()
    argv = spread_multi_value_options(sys.argv[1:] if argv is None else list(argv))
    try:
        # Without standalone mode click returns the command's value, and an interrupted
        # command (Ctrl-C) returns its exit code (130): keep it.
        rv = app(args=argv, standalone_mode=False)
        if isinstance(rv, int) and not isinstance(rv, bool):
            return rv
    except GranmixError as exc:
        for line in str(exc).splitlines():
            err_console.print(f"error: {line}", markup=False)
        return 2
    except ValidationError as exc:
        for line in format_validation_error(exc):
            err_console.print(f"error: {line}", markup=False)
        return 2
    except typer.Exit as exc:
        return exc.exit_code
    except typer.Abort:
        err_console.print("aborted", markup=False)
        return 130
    except Exception as exc:
        # Usage errors of typer's click (typer vendors its own copy: duck-type them).
        if hasattr(exc, "show") and hasattr(exc, "exit_code"):
            exc.show()
            return exc.exit_code
        raise
    return 0


def run() -> None:  # pragma: no cover - console script shim
    sys.exit(main())

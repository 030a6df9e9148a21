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
    from granmix.cli import analysis, bench, export, predict, run, sweep  # noqa: F401


def main(argv: list[str] | None = None) -> int:
    """Entry point: run the app; print expected errors as one line each, exit code 2."""
    _register()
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

"""The ``ctograph`` typer app and its entry point :func:`main`.

Every invalid input ends in one line on standard error naming the parameter
and what is allowed, exit status 2, and no file written; Ctrl-C ends with
status 130 and says so.
"""

from __future__ import annotations

import sys

import typer

from ctograph import __version__
from ctograph.constraints import ConfigError

try:  # typer >= 0.26 vendors click
    from typer._click import exceptions as _click_errors
except ImportError:  # pragma: no cover - older typer on real click
    from click import exceptions as _click_errors

__all__ = ["app", "console", "main", "one_line"]

app = typer.Typer(
    name="ctograph",
    help=(
        "Cooperative target observation on a planar road graph: observers with a sensor "
        "radius keep moving targets in view. Lengths are field units, speeds field units "
        "per step. The model: docs/model.md."
    ),
    no_args_is_help=True,
    add_completion=False,
    pretty_exceptions_enable=False,
    rich_markup_mode=None,
)


def _version(value: bool) -> None:
    if value:
        typer.echo(f"ctograph {__version__}")
        raise typer.Exit()


@app.callback()
def _root(
    version: bool = typer.Option(
        False, "--version", callback=_version, is_eager=True, help="Print the version and exit."
    ),
) -> None:
    """Cooperative target observation on a planar road graph."""


def one_line(message) -> str:
    """A message on one line (runs of white space, newlines included, become one space)."""
    return " ".join(str(message).split())


def console() -> None:
    """The ``ctograph`` command: :func:`main`, then exit with its status.

    After Ctrl-C the process ends at once (``os._exit``), skipping the
    interpreter's teardown of numba, LLVM and the other loaded libraries, which
    takes about a second (several on a loaded machine) and has nothing left to
    do: every output is written whole or not at all before :func:`main` returns.
    """
    import os

    status = main()
    if status == 130:
        sys.stdout.flush()
        sys.stderr.flush()
        os._exit(130)
    sys.exit(status)


def main(argv: list[str] | None = None) -> int:
    """Entry point: run the app, turn every input error into one line and exit status 2."""
    from ctograph.graph import GraphError

    try:
        # Outside standalone mode typer returns, not raises, the status of an exit, and
        # turns Ctrl-C into the status 130.
        status = app(args=argv, prog_name="ctograph", standalone_mode=False)
    except KeyboardInterrupt:  # raised outside the command (while importing, parsing)
        status = 130
    except (ConfigError, GraphError) as exc:
        typer.echo(f"ctograph: error: {one_line(exc)}", err=True)
        return 2
    except OSError as exc:  # the disk, not the input: a full disk, a file gone, no permission
        where = f" ({exc.filename})" if exc.filename else ""
        typer.echo(f"ctograph: error: {one_line(exc.strerror or exc)}{where}", err=True)
        return 2
    except MemoryError:
        typer.echo("ctograph: error: out of memory", err=True)
        return 2
    except _click_errors.NoArgsIsHelpError as exc:
        typer.echo(exc.ctx.get_help() if exc.ctx else one_line(exc.format_message()))
        return 0
    except _click_errors.UsageError as exc:
        typer.echo(f"ctograph: error: {one_line(exc.format_message())}", err=True)
        return 2
    except _click_errors.ClickException as exc:
        typer.echo(f"ctograph: error: {one_line(exc.format_message())}", err=True)
        return exc.exit_code
    except typer.Exit as exc:
        return exc.exit_code
    except typer.Abort:
        status = 130
    if status == 130:
        typer.echo("ctograph: interrupted", err=True)
        return 130
    return status if isinstance(status, int) else 0

"""The ``manip`` command line: a thin layer over the pipeline's stages.

Each group of commands lives in its own module and registers itself on :data:`app`.
Errors the user can cause are :class:`~manipulation.errors.ManipError`: they print one
paragraph and exit with their code; ``--debug`` shows the traceback as well."""

from __future__ import annotations

import importlib
import os
import traceback

import typer

from manipulation.errors import ManipError

app = typer.Typer(
    name="manip",
    help="Manipulation planning on constraint graphs, from one YAML problem file.",
    no_args_is_help=True,
    add_completion=False,
    pretty_exceptions_enable=False,
)

# modules that add commands to ``app``
COMMAND_MODULES = [
    "manipulation.cli.problem",
    "manipulation.cli.plan",
    "manipulation.cli.graph",
    "manipulation.cli.execute",
    "manipulation.cli.export",
    "manipulation.cli.bench",
    "manipulation.cli.view",
]

_debug = False


@app.callback()
def _root(debug: bool = typer.Option(False, "--debug", help="show tracebacks of errors")) -> None:
    global _debug
    _debug = debug or bool(os.environ.get("MANIP_DEBUG"))


def _register() -> None:
    for name in COMMAND_MODULES:
        importlib.import_module(name)


def main(argv: list[str] | None = None) -> int:
    """Entry point of the ``manip`` console script; returns the exit code."""
    _register()
    try:
        # in non-standalone mode click returns the code of typer.Exit instead of raising it
        code = app(args=argv, standalone_mode=False)
    except ManipError as e:
        if _debug:
            traceback.print_exc()
        typer.echo(f"error: {e}", err=True)
        return e.exit_code
    except KeyboardInterrupt:
        typer.echo("interrupted: nothing was written.", err=True)
        return 130
    except typer.Exit as e:
        return e.exit_code
    except typer.Abort:
        typer.echo("aborted.", err=True)
        return 130
    except Exception as e:
        usage_error = getattr(e, "show", None)
        if usage_error is not None and hasattr(e, "exit_code"):  # a usage error of the command line
            usage_error()
            return e.exit_code
        typer.echo(f"internal error: {e.__class__.__name__}: {e}. This is a bug of manip; rerun with --debug and report it.", err=True)
        if _debug:
            traceback.print_exc()
        return 70
    return code if isinstance(code, int) else 0


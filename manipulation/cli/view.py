"""``manip view``: a problem, a plan or an execution report in the browser (viser)."""

from __future__ import annotations

import contextlib
import io
import signal
import time
from pathlib import Path

import typer

from manipulation.cli import app
from manipulation.errors import ManipError


class ViewerMissing(ManipError):
    """viser, the optional dependency of ``manip view``, is not installed."""

    exit_code = 2


def _viser():
    try:
        import viser
    except ImportError:
        raise ViewerMissing("'manip view' needs the viser package, an optional dependency of manip: install it with "
                            "pip install -e \".[viewer]\" (or pip install viser).") from None
    return viser


@app.command()
def view(
    file: Path = typer.Argument(..., help="problem (.yaml), plan (plan.json) or execution report (report.json)", show_default=False),
    port: int = typer.Option(8080, "--port", help="port to serve on (the next free one if taken)"),
    host: str = typer.Option("127.0.0.1", "--host", help="address to listen on (0.0.0.0: every interface)"),
    problem: Path | None = typer.Option(None, "--problem", help="problem file (default: the one the plan names)"),
    plan: Path | None = typer.Option(None, "--plan", help="a report's plan file (default: the one the report names)"),
    export: Path | None = typer.Option(None, "--export", help="write a self-contained HTML page that plays without a server, and exit"),
) -> None:
    """Show a problem, a plan or a run in 3D in the browser; Ctrl-C stops the server."""
    if not 1024 <= port <= 65535:
        raise typer.BadParameter(f"{port} is not a port manip can serve on: give one in 1024..65535.", param_hint="--port")
    viser = _viser()
    from manipulation.viewer.sources import open_view_input

    view_input = open_view_input(file, problem, plan)
    with contextlib.redirect_stdout(io.StringIO()):  # viser's banner: the URL line below says it
        server = viser.ViserServer(host=host, port=port, verbose=False)
    try:
        if export is not None:
            from manipulation.viewer.export import export_html

            frames = export_html(server, view_input, export)
            typer.echo(f"wrote {export} ({frames} frames); open it in a browser, no server needed.")
            return
        _serve(server, view_input)
    finally:
        with contextlib.redirect_stdout(io.StringIO()):
            server.stop()


def _interrupt(signum, frame) -> None:
    raise KeyboardInterrupt


def _serve(server, view_input) -> None:
    from manipulation.viewer.app import Viewer

    viewer = Viewer(server, view_input)
    signal.signal(signal.SIGTERM, _interrupt)  # a service manager's stop ends it as Ctrl-C does
    shown = "localhost" if server.get_host() in ("0.0.0.0", "127.0.0.1", "::") else server.get_host()
    typer.echo(f"manip view: {view_input.kind} {view_input.path} at http://{shown}:{server.get_port()} (Ctrl-C stops)")
    try:
        while True:
            time.sleep(3600)
    except KeyboardInterrupt:
        typer.echo("manip view: stopped.")
    finally:
        viewer.close()

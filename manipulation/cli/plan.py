"""``manip plan`` (plan a problem, write the plan file) and ``manip check-plan``."""

from __future__ import annotations

import sys
import time
from pathlib import Path

import typer

from manipulation import api
from manipulation.cli import app
from manipulation.planning.diagnostics import Diagnostics


def _progress_bar(quiet: bool):
    """A callback showing the planner's counters on stderr (``None`` when quiet)."""
    if quiet:
        return None, None
    from tqdm import tqdm

    bar = tqdm(total=None, unit=" it", file=sys.stderr, leave=False, dynamic_ncols=True)

    def update(d: Diagnostics) -> None:
        bar.set_postfix_str(f"nodes {d.nodes}, deepest '{d.deepest_state or '-'}'", refresh=False)
        bar.update(d.iterations - bar.n)  # redraws at most every tqdm.mininterval

    return update, bar


@app.command()
def plan(
    file: Path = typer.Argument(..., help="problem file (YAML)", show_default=False),
    output: Path = typer.Option(Path("plan.json"), "-o", "--output", help="plan file to write"),
    seed: int | None = typer.Option(None, "--seed", help="random seed (default: the problem's planner.seed)"),
    timeout: float | None = typer.Option(None, "--timeout", help="seconds (default: the problem's planner.timeout)"),
    planner: str | None = typer.Option(None, "--planner", help="sequence or rrt (default: the problem's planner.planner)"),
    quiet: bool = typer.Option(False, "--quiet", "-q", help="no progress bar"),
) -> None:
    """Plan a manipulation path on the constraint graph and write it as a plan file."""
    started = time.monotonic()
    problem = api.load(file)
    update, bar = _progress_bar(quiet)
    try:
        result = problem.plan(planner, seed, timeout, progress=update, started=started)
    except api.InvalidArgument as e:
        raise typer.BadParameter(str(e), param_hint="--planner") from None
    finally:
        if bar is not None:
            bar.close()
    result.save(output)
    if not quiet:
        typer.echo(f"{output}: {len(result.segments)} segments, {result.waypoints} waypoints, {result.duration:.1f} s of "
                   f"motion; planned in {result.record.solve_s:.2f} s ({result.record.planner}, seed {result.record.seed})",
                   err=True)


@app.command("check-plan")
def check_plan(
    plan_file: Path = typer.Argument(..., help="plan file (JSON) written by 'manip plan'", show_default=False),
    problem: Path | None = typer.Option(None, "--problem", help="problem file (default: the one the plan names)"),
) -> None:
    """Re-validate a plan against its problem, sampling every segment densely."""
    result = api.load_plan(plan_file, problem).check()
    if result.problem_changed:
        typer.echo(f"warning: {result.problem} changed since the plan was made (sha256 differs); checking against its "
                   "current content.", err=True)
    result.raise_for_failures()
    typer.echo(f"{plan_file}: valid ({result.segments} segments checked against {result.problem})")

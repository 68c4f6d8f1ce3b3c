"""``manip plan`` (plan a problem, write the plan file) and ``manip check-plan``."""

from __future__ import annotations

import sys
import time
from pathlib import Path

import typer

from manipulation.cli import app
from manipulation.errors import ManipError
from manipulation.planning.diagnostics import Diagnostics
from manipulation.planning.plan_file import file_sha256, read_plan, write_plan
from manipulation.scene import build_scene
from manipulation.spec import load_problem


class PlanInvalid(ManipError):
    """A plan file fails its re-validation."""

    exit_code = 1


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
    from manipulation.planning.planner import PLANNERS, plan as run_planner

    started = time.monotonic()
    loaded = load_problem(file)
    settings = loaded.problem.planner
    planner = planner or settings.planner
    if planner not in PLANNERS:
        raise typer.BadParameter(f"'{planner}' is not a planner; use one of {', '.join(PLANNERS)}", param_hint="--planner")
    scene = build_scene(loaded)
    update, bar = _progress_bar(quiet)
    try:
        result = run_planner(scene, planner, settings.seed if seed is None else seed,
                             settings.timeout if timeout is None else timeout, update, started)
    finally:
        if bar is not None:
            bar.close()
    write_plan(output, result)
    n = sum(len(s.waypoints) for s in result.segments)
    duration = sum(float(s.times[-1]) for s in result.segments)
    if not quiet:
        typer.echo(f"{output}: {len(result.segments)} segments, {n} waypoints, {duration:.1f} s of motion; "
                   f"planned in {result.solve_s:.2f} s ({result.planner}, seed {result.seed})", err=True)


@app.command("check-plan")
def check_plan(
    plan_file: Path = typer.Argument(..., help="plan file (JSON) written by 'manip plan'", show_default=False),
    problem: Path | None = typer.Option(None, "--problem", help="problem file (default: the one the plan names)"),
) -> None:
    """Re-validate a plan against its problem, sampling every segment densely."""
    from manipulation.planning.validation.check import PlanChecker

    p = read_plan(plan_file)
    path = problem or Path(p.problem)
    scene = build_scene(load_problem(path))
    if file_sha256(path) != p.problem_sha256:
        typer.echo(f"warning: {path} changed since the plan was made (sha256 differs); checking against its current content.", err=True)
    failures = PlanChecker(scene).failures(p)
    if failures:
        raise PlanInvalid(f"{plan_file}: invalid plan: " + "; ".join(str(f) for f in failures)
                          + ". Re-plan with 'manip plan'.")
    typer.echo(f"{plan_file}: valid ({len(p.segments)} segments checked against {path})")

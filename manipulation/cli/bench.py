"""``manip bench plan`` (planners over many seeds) and ``manip bench execute`` (success
rates under random perturbations, with vision on and off): JSON lines on stdout, run on
local processes (``--jobs``) or a Ray cluster (``--ray``)."""

from __future__ import annotations

import json
from collections.abc import Iterable
from pathlib import Path

import click
import typer
from typer.core import TyperCommand

from manipulation import api
from manipulation.cli import app
from manipulation.cli.execute import vision_flag
from manipulation.errors import Interrupted
from manipulation.parallel import Workers

bench_app = typer.Typer(help="Measure what a stage does over many runs (JSON lines on stdout).", no_args_is_help=True)
app.add_typer(bench_app, name="bench")

JOBS_HELP = "runs at a time, each in a fresh local process"
RAY_HELP = "spread the runs over the Ray cluster at ADDRESS, or 'auto' (needs the 'cluster' extra; --jobs is then ignored)"


class _PlannersCommand(TyperCommand):
    """``--planners sequence rrt``: the planner names that follow the option are its values
    (click gives an option one value per occurrence), as are commas: ``--planners sequence,rrt``."""

    def parse_args(self, ctx: click.Context, args: list[str]) -> list[str]:
        from manipulation.planning.planner import PLANNERS

        spread: list[str] = []
        rest = iter(args)
        for arg in rest:
            if arg != "--planners":
                spread.append(arg)
                continue
            values = [v for v in next(rest, "").split(",") if v]
            for arg in rest:
                if arg not in PLANNERS:
                    spread += [f"--planners={v}" for v in values] + [arg]
                    break
                values.append(arg)
            else:
                spread += [f"--planners={v}" for v in values]
        return super().parse_args(ctx, spread)


def _printed(lines: Iterable[dict], total: int) -> list[dict]:
    """Each line printed as it comes; Ctrl-C stops the workers and says how far it got."""
    out: list[dict] = []
    try:
        for line in lines:
            typer.echo(json.dumps(line))
            out.append(line)
    except KeyboardInterrupt:
        raise Interrupted(f"interrupted after {len(out)} of {total} runs (their lines are above); "
                          "the workers were stopped, no run is left running.") from None
    return out


@bench_app.command("plan", cls=_PlannersCommand)
def bench_plan(
    files: list[Path] = typer.Argument(..., help="problem files (YAML)", show_default=False),
    seeds: str = typer.Option("1-10", "--seeds", help="seeds: 7, 1-100, 1,5,9 or 1-10,20"),
    planners: list[str] = typer.Option([], "--planners", help="sequence and/or rrt: --planners sequence rrt (default: each problem's planner.planner)"),
    timeout: float | None = typer.Option(None, "--timeout", help="seconds per plan (default: each problem's planner.timeout)"),
    jobs: int = typer.Option(1, "--jobs", "-j", min=1, help=JOBS_HELP),
    ray: str | None = typer.Option(None, "--ray", metavar="ADDRESS", help=RAY_HELP),
) -> None:
    """Plan every (problem, seed, planner), each in a fresh process; one JSON line per run on stdout (problem,
    planner, seed, success, time, segments, error), then a table per problem and planner on stderr (success rate,
    median and max time of the successful runs)."""
    from manipulation.planning.bench import parse_seeds, summary_rows, summary_table

    seed_list = parse_seeds(seeds)
    lines = api.bench_plan(files, seed_list, planners or None, timeout=timeout, jobs=jobs, ray=ray)
    done = _printed(lines, len(files) * max(len(planners), 1) * len(seed_list))
    typer.echo(summary_table(summary_rows(done)), err=True)


@bench_app.command("execute")
def bench_execute(
    file: Path = typer.Argument(..., help="problem file (YAML)", show_default=False),
    trials: int = typer.Option(20, "--trials", min=1, help="perturbation draws"),
    perturb_range: str = typer.Option("0.03,15deg", "--perturb-range", help="SHIFT,TURN: largest shift (m) and turn of the objects"),
    vision: str = typer.Option("both", "--vision", help="on, off or both (the same draws)"),
    seed: int = typer.Option(0, "--seed", help="seed of the plan and of the draws (trial k uses seed + k)"),
    jobs: int = typer.Option(1, "--jobs", "-j", min=1, help="trials at a time, each in a fresh local process (1: all in this one)"),
    ray: str | None = typer.Option(None, "--ray", metavar="ADDRESS", help=RAY_HELP),
) -> None:
    """Plan once, execute N perturbed trials; one JSON line per trial, then a summary line."""
    from manipulation.execution import parse_range
    from manipulation.execution.bench import draw_trials, summarize, trial_lines

    vision_flag(vision, allow_both=True)
    shift, turn = parse_range(perturb_range)
    problem = api.load(file)
    plan = problem.plan(seed=seed)
    modes = {"on": (True,), "off": (False,), "both": (True, False)}[vision]
    draws = draw_trials(problem.scene.objects, trials, shift, turn, seed, modes)
    done = _printed(trial_lines(problem.scene, plan.record, plan.roles, draws, Workers(jobs, ray)), len(draws))
    typer.echo(json.dumps({**summarize(done), "problem": str(file), "perturb_range": perturb_range, "seed": seed}))


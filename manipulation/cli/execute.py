"""``manip execute`` (run a plan in MuJoCo, write the report) and ``manip bench execute``
(success rates under random perturbations, with vision on and off)."""

from __future__ import annotations

import json
import sys
from pathlib import Path

import typer

from manipulation.cli import app
from manipulation.io import write_atomic, write_json_atomic

bench_app = typer.Typer(help="Measure what a stage does over many runs (JSON lines on stdout).", no_args_is_help=True)
app.add_typer(bench_app, name="bench")

VISION_CHOICES = ("on", "off", "both")


def _vision_flag(value: str | None, allow_both: bool = False) -> str | None:
    allowed = VISION_CHOICES if allow_both else VISION_CHOICES[:2]
    if value is not None and value not in allowed:
        raise typer.BadParameter(f"'{value}' is not one of {', '.join(allowed)}", param_hint="--vision")
    return value


def _progress(total: float, quiet: bool):
    if quiet:
        return None, None
    from tqdm import tqdm

    bar = tqdm(total=round(total, 2), unit=" s", file=sys.stderr, leave=False, dynamic_ncols=True,
               bar_format="{l_bar}{bar}| {n:.1f}/{total:.1f} s simulated [{elapsed}<{remaining}]")

    def update(t: float) -> None:
        if t - bar.n >= 0.1:
            bar.update(min(t, bar.total) - bar.n)

    return update, bar


@app.command()
def execute(
    plan_file: Path = typer.Argument(..., help="plan file (JSON) written by 'manip plan'", show_default=False),
    output: Path | None = typer.Option(None, "-o", "--output", help="report file (JSON) to write"),
    problem: Path | None = typer.Option(None, "--problem", help="problem file (default: the one the plan names)"),
    vision: str | None = typer.Option(None, "--vision", help="on or off (default: the problem's execution.vision)"),
    perturb: list[str] = typer.Option([], "--perturb", help="OBJECT:dx,dy,dyaw: move the real object before running (repeatable)"),
    perturb_range: str | None = typer.Option(None, "--perturb-range", help="SHIFT,TURN: move every object at random within it (with --seed)"),
    seed: int = typer.Option(0, "--seed", help="seed of the random perturbation of --perturb-range"),
    plot: Path | None = typer.Option(None, "--plot", help="PNG of the task errors over time"),
    video: Path | None = typer.Option(None, "--video", help="MP4 (H.264) from an offscreen camera"),
    mcap: Path | None = typer.Option(None, "--mcap", help="MCAP for Foxglove: joint states, transforms, images, detections, errors"),
    realtime: bool = typer.Option(False, "--realtime", help="pace the simulation to the wall clock"),
    dump_stacks: Path | None = typer.Option(None, "--dump-stacks", help="write the synthesized task stacks (JSON) and go on"),
    quiet: bool = typer.Option(False, "--quiet", "-q", help="no progress bar, no summary line"),
) -> None:
    """Execute a plan in MuJoCo with one task stack per segment; exit 4 if it fails."""
    import numpy as np

    from manipulation.control import stacks_to_json
    from manipulation.execution import ExecutionOptions, classify, execute as run, failure_error, parse_perturbation, parse_range, random_perturbation
    from manipulation.execution.plan_input import load_plan_for
    from manipulation.execution.stacks import planned_stacks
    from manipulation.graph import compile_graph

    _vision_flag(vision)
    plan, scene, path = load_plan_for(plan_file, problem)
    roles = classify(compile_graph(scene), scene, plan)
    perturbations = [parse_perturbation(p, scene.objects) for p in perturb]
    if perturb_range is not None:
        shift, turn = parse_range(perturb_range)
        rng = np.random.default_rng(seed)
        perturbations += [random_perturbation(o, shift, turn, rng) for o in scene.objects]
    if dump_stacks is not None:
        write_atomic(dump_stacks, stacks_to_json(planned_stacks(scene, plan, roles), plan.problem_sha256) + "\n")
    from manipulation.simulation import build_mujoco_model

    mj = build_mujoco_model(scene)
    use_vision = scene.problem.execution.vision if vision is None else vision == "on"
    if vision == "on" and not (scene.cameras and scene.markers) and not quiet:
        typer.echo(f"note: {path.name} declares no {'camera' if not scene.cameras else 'marker'}: executing without vision.", err=True)
    from manipulation.execution.recording import Recordings

    recordings = Recordings(scene, mj, video, mcap, use_vision)
    total = sum(float(s.times[-1]) for s in plan.segments)
    update, bar = _progress(total, quiet)
    options = ExecutionOptions(vision=use_vision, perturbations=tuple(perturbations), realtime=realtime,
                               progress=update, **recordings.options())
    try:
        report, trace = run(scene, plan, roles, options, str(plan_file), mj)
    except BaseException:
        recordings.close(keep=False)
        raise
    finally:
        if bar is not None:
            bar.close()
    recordings.close(report)
    if output is not None:
        write_json_atomic(output, report.to_dict())
    if plot is not None:
        from manipulation.execution.plot import plot_trace

        plot_trace(trace, plot, f"{path.name}: {'success' if report.success else 'failed'}", holes=report.holes)
    if not quiet:
        errors = ", ".join(f"{k} {1000 * v.position_error:.1f} mm / {np.degrees(v.angle_error):.2f} deg"
                           for k, v in report.objects.items())
        if report.holes:
            worst = max(report.holes.values(), key=lambda h: h.position_error)
            errors = (f"{sum(h.within_tolerance for h in report.holes.values())} of {len(report.holes)} holes within "
                      f"1 mm / 1 deg, the worst {1000 * worst.position_error:.2f} mm / {np.degrees(worst.axis_error):.2f} deg")
        typer.echo(f"{plan_file}: {'success' if report.success else 'FAILED'}; {len(report.segments)} segments, "
                   f"{report.simulated_s:.1f} s simulated in {report.wall_s:.1f} s"
                   f" (vision {'on' if report.vision else 'off'}); final error {errors or '-'}", err=True)
    if not report.success:
        raise failure_error(report)


@bench_app.command("execute")
def bench_execute(
    file: Path = typer.Argument(..., help="problem file (YAML)", show_default=False),
    trials: int = typer.Option(20, "--trials", min=1, help="perturbation draws"),
    perturb_range: str = typer.Option("0.03,15deg", "--perturb-range", help="SHIFT,TURN: largest shift (m) and turn of the objects"),
    vision: str = typer.Option("both", "--vision", help="on, off or both (the same draws)"),
    seed: int = typer.Option(0, "--seed", help="seed of the plan and of the draws (trial k uses seed + k)"),
    jobs: int = typer.Option(1, "--jobs", "-j", min=1, help="trials run in parallel processes"),
) -> None:
    """Plan once, execute N perturbed trials; one JSON line per trial, then a summary line."""
    from manipulation.execution import classify, parse_range
    from manipulation.execution.bench import draw_trials, run_trials, summarize
    from manipulation.graph import compile_graph
    from manipulation.planning.planner import plan as run_planner
    from manipulation.scene import build_scene
    from manipulation.spec import load_problem

    _vision_flag(vision, allow_both=True)
    shift, turn = parse_range(perturb_range)
    scene = build_scene(load_problem(file))
    settings = scene.problem.planner
    plan = run_planner(scene, settings.planner, seed, settings.timeout)
    roles = classify(compile_graph(scene), scene, plan)
    modes = {"on": (True,), "off": (False,), "both": (True, False)}[vision]
    draws = draw_trials(scene.objects, trials, shift, turn, seed, modes)

    def emit(line: dict) -> None:
        typer.echo(json.dumps(line))

    lines = run_trials(scene, plan, roles, draws, jobs, emit)
    typer.echo(json.dumps({**summarize(lines), "problem": str(file), "perturb_range": perturb_range, "seed": seed}))

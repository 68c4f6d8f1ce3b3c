"""``manip execute``: run a plan in MuJoCo, write the report."""

from __future__ import annotations

import sys
from pathlib import Path

import typer

from manipulation import api
from manipulation.cli import app
from manipulation.io import write_atomic

VISION_CHOICES = ("on", "off", "both")


def vision_flag(value: str | None, allow_both: bool = False) -> str | None:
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

    vision_flag(vision)
    run = api.load_plan(plan_file, problem)
    scene = run.problem.scene
    perturbations = run.perturbations(perturb, perturb_range, seed)
    if dump_stacks is not None:
        write_atomic(dump_stacks, run.stacks_json())
    use_vision = None if vision is None else vision == "on"
    if vision == "on" and not (scene.cameras and scene.markers) and not quiet:
        typer.echo(f"note: {run.problem.path.name} declares no {'camera' if not scene.cameras else 'marker'}: "
                   "executing without vision.", err=True)
    update, bar = _progress(run.duration, quiet)
    try:
        report = run.execute(use_vision, perturb=perturbations, video=video, mcap=mcap, realtime=realtime,
                             progress=update)
    finally:
        if bar is not None:
            bar.close()
    if output is not None:
        report.save(output)
    if plot is not None:
        report.plot(plot)
    if not quiet:
        errors = ", ".join(f"{k} {1000 * p:.1f} mm / {np.degrees(a):.2f} deg" for k, (p, a) in report.final_errors().items())
        typer.echo(f"{plan_file}: {'success' if report.success else 'FAILED'}; {len(report.record.segments)} segments, "
                   f"{report.record.simulated_s:.1f} s simulated in {report.record.wall_s:.1f} s"
                   f" (vision {'on' if report.record.vision else 'off'}); final error {errors or '-'}", err=True)
    report.raise_for_failure()

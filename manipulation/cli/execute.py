"""``manip execute``: run a plan in MuJoCo (with disturbances and recovery), write the report."""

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
        if t > bar.total:  # a recovery lengthened the run past the plan's duration
            bar.total = round(t + 1.0, 2)
        if t - bar.n >= 0.1:
            bar.update(t - bar.n)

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
    disturb: list[str] = typer.Option([], "--disturb", help="OBJECT:push:dx,dy,dyaw@t=T, OBJECT:drop@segment=K, "
                                      "OBJECT:occlude@t=T1..T2: change the world during the run (repeatable)"),
    recover: bool | None = typer.Option(None, "--recover/--no-recover", help="monitor the segments, re-localize and "
                                        "replan when the world leaves the plan (default: the problem's execution.recover)"),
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
        report = run.execute(use_vision, perturb=perturbations, disturb=disturb, recover=recover, video=video, mcap=mcap,
                             realtime=realtime, progress=update)
    finally:
        if bar is not None:
            bar.close()
    if output is not None:
        report.save(output)
    if plot is not None:
        report.plot(plot)
    if not quiet:
        errors = ", ".join(f"{k} {1000 * p:.1f} mm / {np.degrees(a):.2f} deg" for k, (p, a) in report.final_errors().items())
        holes = report.record.holes
        if holes:
            worst = max(holes.values(), key=lambda h: h.position_error)
            errors = (f"{sum(h.within_tolerance for h in holes.values())} of {len(holes)} holes within "
                      f"1 mm / 1 deg, the worst {1000 * worst.position_error:.2f} mm / {np.degrees(worst.axis_error):.2f} deg")
        typer.echo(f"{plan_file}: {'success' if report.success else 'FAILED'}; {len(report.record.segments)} segments, "
                   f"{report.record.simulated_s:.1f} s simulated in {report.record.wall_s:.1f} s"
                   f" (vision {'on' if report.record.vision else 'off'}); final error {errors or '-'}", err=True)
        for r in report.record.recoveries:
            typer.echo(f"  recovery at t = {r['t']:.2f} s ({r['cause']}): {r['outcome']}"
                       + (f" from '{r['state']}'" if r["state"] else "")
                       + (f", planned in {r['planning_s']:.2f} s" if r["planning_s"] is not None else ""), err=True)
    report.raise_for_failure()

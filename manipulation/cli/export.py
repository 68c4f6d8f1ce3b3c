"""``manip export``: a plan in the formats other tools open (Foxglove's MCAP, ROS's
JointTrajectory as JSON)."""

from __future__ import annotations

from pathlib import Path

import typer

from manipulation.cli import app
from manipulation.errors import ManipError
from manipulation.planning.export import MCAP_RATE


class NothingToExport(ManipError):
    """``manip export`` was given no output, or a plan without motion."""

    exit_code = 2


@app.command()
def export(
    plan_file: Path = typer.Argument(..., help="plan file (JSON) written by 'manip plan'", show_default=False),
    mcap: Path | None = typer.Option(None, "--mcap", help="MCAP for Foxglove: joint states, transforms, geometry, segments"),
    joint_trajectory: Path | None = typer.Option(None, "--joint-trajectory", help="JSON: a ROS JointTrajectory per robot"),
    problem: Path | None = typer.Option(None, "--problem", help="problem file (default: the one the plan names)"),
    rate: float = typer.Option(MCAP_RATE, "--rate", min=1.0, max=10000.0, help="samples per second of the MCAP"),
    quiet: bool = typer.Option(False, "--quiet", "-q", help="no summary line"),
) -> None:
    """Export a plan for other tools: --mcap (Foxglove) and/or --joint-trajectory (ROS-style JSON)."""
    from manipulation import api
    from manipulation.io import write_json_atomic
    from manipulation.planning.export import joint_trajectories, write_plan_mcap

    if mcap is None and joint_trajectory is None:
        raise NothingToExport(f"{plan_file}: nothing to export. Give --mcap FILE.mcap and/or --joint-trajectory FILE.json.")
    run = api.load_plan(plan_file, problem)
    plan, scene = run.record, run.problem.scene
    if not plan.segments:
        raise NothingToExport(f"{plan_file}: the plan has no segment, there is no motion to export. Re-plan with 'manip plan'.")
    written = []
    if joint_trajectory is not None:
        doc = joint_trajectories(scene, plan, str(plan_file))
        write_json_atomic(joint_trajectory, doc)
        robots = doc["trajectories"]
        points = len(next(iter(robots.values()))["points"]) if robots else 0
        written.append(f"{joint_trajectory} ({len(robots)} robot{'s' * (len(robots) != 1)}, {points} points each)")
    if mcap is not None:
        samples = write_plan_mcap(mcap, scene, plan, rate)
        written.append(f"{mcap} ({samples} samples at {rate:g} Hz)")
    if not quiet:
        typer.echo(f"{plan_file}: wrote " + ", ".join(written), err=True)

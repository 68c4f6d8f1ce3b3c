#!/usr/bin/env python
"""Execution speed and robustness on a bundled problem (default panda_box).

usage: python benchmarks/bench_execution.py [--problem panda_box] [--trials 20] [--jobs 1] [--seed 0]
prints JSON lines:
  {"bench": "simulation", mode, simulated_s, wall_s, real_time_factor}
      MuJoCo alone, one servo command per step: mode "physics" without images,
      "camera_30hz" with every camera of the problem rendered at 30 Hz;
  {"bench": "execution", vision, simulated_s, wall_s, real_time_factor, success, frames, render_ms, detect_ms}
      the whole closed loop on a plan (controller, kinematics, servos, physics; with
      vision, the cameras rendered at their rate and the markers detected and filtered
      while a segment needs them);
  {"bench": "robustness", ...}
      the summary of `manip bench execute` (success rates with vision on and off over the
      same random perturbations, final errors), after one line per trial.
"""

from __future__ import annotations

import argparse
import json
import time
from pathlib import Path

from manipulation.simulation import Simulator, build_mujoco_model  # first: sets MUJOCO_GL
from manipulation.execution import ExecutionOptions, classify, execute, parse_range
from manipulation.execution.bench import draw_trials, summarize, trial_lines
from manipulation.parallel import Workers
from manipulation.graph import compile_graph
from manipulation.planning.planner import plan as run_planner
from manipulation.scene import build_scene
from manipulation.spec import load_problem

PROBLEMS = Path(__file__).resolve().parents[1] / "problems"


def emit(line: dict) -> None:
    print(json.dumps(line), flush=True)


def simulation_speed(scene, mj, seconds: float, cameras: bool) -> dict:
    with Simulator(mj) as sim:
        q = sim.configuration()
        names = list(scene.cameras) if cameras else []
        for c in names:
            sim.render(c)  # GL contexts are created once, not timed
        period, next_frame = 1.0 / 30.0, 0.0
        steps = int(seconds / sim.timestep)
        t0 = time.perf_counter()
        for _ in range(steps):
            sim.command(q)
            sim.step()
            if names and sim.time >= next_frame:
                next_frame += period
                for c in names:
                    sim.render(c)
        wall = time.perf_counter() - t0
    return {"bench": "simulation", "mode": "camera_30hz" if cameras else "physics", "cameras": names,
            "simulated_s": round(steps * mj.model.opt.timestep, 3), "wall_s": round(wall, 3),
            "real_time_factor": round(steps * mj.model.opt.timestep / wall, 3)}


def execution_speed(scene, plan, roles, mj, vision: bool) -> dict:
    report, _ = execute(scene, plan, roles, ExecutionOptions(vision=vision), mj=mj)
    p = report.perception
    return {"bench": "execution", "vision": report.vision, "simulated_s": round(report.simulated_s, 3),
            "wall_s": round(report.wall_s, 3), "real_time_factor": round(report.simulated_s / report.wall_s, 3),
            "success": report.success, "frames": p.get("frames", 0), "render_ms": round(p.get("render_ms", 0.0), 2),
            "detect_ms": round(p.get("detect_ms", 0.0), 2)}


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--problem", default="panda_box")
    ap.add_argument("--trials", type=int, default=20)
    ap.add_argument("--perturb-range", default="0.03,15deg")
    ap.add_argument("--jobs", type=int, default=1)
    ap.add_argument("--seed", type=int, default=0)
    ap.add_argument("--seconds", type=float, default=4.0, help="simulated time of the simulation-speed runs")
    args = ap.parse_args()
    scene = build_scene(load_problem(PROBLEMS / f"{args.problem}.yaml"))
    mj = build_mujoco_model(scene)
    emit(simulation_speed(scene, mj, args.seconds, cameras=False))
    if scene.cameras:
        emit(simulation_speed(scene, mj, args.seconds, cameras=True))
    plan = run_planner(scene, scene.problem.planner.planner, args.seed, scene.problem.planner.timeout)
    roles = classify(compile_graph(scene), scene, plan)
    emit(execution_speed(scene, plan, roles, mj, vision=False))
    if scene.cameras and scene.markers:
        emit(execution_speed(scene, plan, roles, mj, vision=True))
    if args.trials > 0:
        shift, turn = parse_range(args.perturb_range)
        trials = draw_trials(scene.objects, args.trials, shift, turn, args.seed, (True, False))
        lines = []
        for line in trial_lines(scene, plan, roles, trials, Workers(args.jobs)):
            emit({"bench": "trial", **line})
            lines.append(line)
        emit({"bench": "robustness", "problem": args.problem, "perturb_range": args.perturb_range, **summarize(lines)})


if __name__ == "__main__":
    main()

"""Robustness measured: one plan, many executions with the real objects moved at random
within a range (the same draw with vision on and off, so the two rates compare trial by
trial)."""

from __future__ import annotations

import math
from collections.abc import Callable, Iterable
from dataclasses import dataclass

import numpy as np

from manipulation.execution.executor import ExecutionOptions, execute
from manipulation.execution.perturbation import Perturbation, random_perturbation
from manipulation.execution.segments import classify
from manipulation.graph import compile_graph
from manipulation.scene import build_scene
from manipulation.spec import load_problem


@dataclass(frozen=True)
class Trial:
    index: int
    vision: bool
    perturbations: tuple[Perturbation, ...]


def draw_trials(objects: Iterable[str], trials: int, shift: float, turn: float, seed: int,
                modes: tuple[bool, ...]) -> list[Trial]:
    """Trial k perturbs every object with the generator seeded ``seed + k``, once per mode."""
    out = []
    for k in range(trials):
        rng = np.random.default_rng(seed + k)
        draw = tuple(random_perturbation(o, shift, turn, rng) for o in objects)
        out.extend(Trial(k, vision, draw) for vision in modes)
    return out


def run_trial(scene, plan, roles, trial: Trial, mj=None) -> dict:
    """One JSON line: the trial, its success, failure reason and final object errors."""
    report, _ = execute(scene, plan, roles, ExecutionOptions(vision=trial.vision, perturbations=trial.perturbations), mj=mj)
    return {
        "trial": trial.index,
        "vision": trial.vision,
        "perturb": [p.text() for p in trial.perturbations],
        "success": report.success,
        "failure": None if report.failure is None else {"segment": report.failure.segment, "reason": report.failure.reason},
        "objects": {k: {"position_error": v.position_error, "angle_error": v.angle_error} for k, v in report.objects.items()},
        "holes_planned": sum(r.action == "grasp" and not scene.problem.objects[r.obj].movable for r in roles),
        "holes": {k: {"position_error": v.position_error, "axis_error": v.axis_error, "within_tolerance": v.within_tolerance}
                  for k, v in report.holes.items()},
        "simulated_s": report.simulated_s,
        "wall_s": report.wall_s,
    }


def summarize(lines: list[dict]) -> dict:
    """Success rate and final errors (median, worst over the objects) per vision mode."""
    out: dict = {"summary": True, "trials": len({x["trial"] for x in lines})}
    for vision in (True, False):
        rows = [x for x in lines if x["vision"] is vision]
        if not rows:
            continue
        pos = [e["position_error"] for x in rows for e in x["objects"].values()]
        ang = [e["angle_error"] for x in rows for e in x["objects"].values()]
        reasons: dict[str, int] = {}
        for x in rows:
            if not x["success"]:
                r = x["failure"]["reason"] if x["failure"] else ("holes_missed" if x.get("holes") else "off_goal")
                reasons[r] = reasons.get(r, 0) + 1
        out["vision_on" if vision else "vision_off"] = {
            "success_rate": sum(x["success"] for x in rows) / len(rows),
            "runs": len(rows),
            "position_error_median": float(np.median(pos)) if pos else None,
            "position_error_max": float(np.max(pos)) if pos else None,
            "angle_error_median_deg": math.degrees(float(np.median(ang))) if ang else None,
            "angle_error_max_deg": math.degrees(float(np.max(ang))) if ang else None,
            "failures": reasons,
            "realtime_factor": sum(x["simulated_s"] for x in rows) / max(sum(x["wall_s"] for x in rows), 1e-9),
            **_hole_summary(rows),
        }
    return out


def _hole_summary(rows: list[dict]) -> dict:
    """A visit task's holes: the share within tolerance (1 mm, 1 deg) over every hole of
    every run (a hole a failed run never reached counts as missed), and the share of runs
    with all of them within."""
    expected = max((x.get("holes_planned", 0) for x in rows), default=0)
    if not expected:
        return {}
    within = [sum(h["within_tolerance"] for h in x["holes"].values()) for x in rows]
    pos = [h["position_error"] for x in rows for h in x["holes"].values()]
    ang = [h["axis_error"] for x in rows for h in x["holes"].values()]
    return {
        "holes_within_rate": sum(within) / (expected * len(rows)),
        "runs_all_holes_within_rate": sum(w == expected and x["success"] for w, x in zip(within, rows)) / len(rows),
        "hole_position_error_median": float(np.median(pos)),
        "hole_position_error_max": float(np.max(pos)),
        "hole_axis_error_median_deg": math.degrees(float(np.median(ang))),
        "hole_axis_error_max_deg": math.degrees(float(np.max(ang))),
    }


_CONTEXT: tuple | None = None  # (scene, plan, roles, mj) of a worker process


def _start_worker(problem_path: str, plan) -> None:
    """Build the scene in the worker: a process started afresh shares no GL or solver
    state with its parent (a forked one would inherit a rendering context and hang)."""
    global _CONTEXT
    from manipulation.simulation import build_mujoco_model

    scene = build_scene(load_problem(problem_path))
    _CONTEXT = (scene, plan, classify(compile_graph(scene), scene, plan), build_mujoco_model(scene))


def _worker(trial: Trial) -> dict:
    scene, plan, roles, mj = _CONTEXT
    return run_trial(scene, plan, roles, trial, mj)


def run_trials(scene, plan, roles, trials: list[Trial], jobs: int = 1,
               on_line: Callable[[dict], None] | None = None) -> list[dict]:
    """Every trial's line, in order; ``jobs`` > 1 runs them in that many fresh processes."""
    lines = []
    if jobs <= 1:
        from manipulation.simulation import build_mujoco_model

        mj = build_mujoco_model(scene)
        for trial in trials:
            lines.append(run_trial(scene, plan, roles, trial, mj))
            if on_line:
                on_line(lines[-1])
        return lines
    import multiprocessing as mp

    with mp.get_context("spawn").Pool(jobs, _start_worker, (str(scene.loaded.path), plan)) as pool:
        for line in pool.imap(_worker, trials):
            lines.append(line)
            if on_line:
                on_line(line)
    return lines

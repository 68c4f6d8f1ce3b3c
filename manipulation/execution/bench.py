"""Robustness measured: one plan, many executions with the real objects moved at random
within a range (the same draw with vision on and off, so the two rates compare trial by
trial)."""

from __future__ import annotations

import math
from collections.abc import Iterable, Iterator
from dataclasses import dataclass
from pathlib import Path

import numpy as np

from manipulation.execution.executor import ExecutionOptions, execute
from manipulation.execution.perturbation import Perturbation, random_perturbation
from manipulation.execution.segments import classify
from manipulation.graph import compile_graph
from manipulation.parallel import Workers, run_each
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
                r = x["failure"]["reason"] if x["failure"] else "off_goal"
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
        }
    return out


@dataclass(frozen=True)
class TrialTask:
    """What a worker needs for one trial: the problem file (absolute: a Ray worker runs
    elsewhere), the plan and the trial."""

    problem: str
    plan: object
    trial: Trial


_CONTEXTS: dict[str, tuple] = {}  # problem path -> (scene, roles, mj) of this process


def _context(problem: str, plan) -> tuple:
    """The scene, segment roles and MuJoCo model, built in the worker: a fresh process
    shares no GL or solver state with its parent (a forked one would inherit a rendering
    context and hang)."""
    if problem not in _CONTEXTS:
        from manipulation.simulation import build_mujoco_model

        scene = build_scene(load_problem(problem))
        _CONTEXTS[problem] = (scene, classify(compile_graph(scene), scene, plan), build_mujoco_model(scene))
    return _CONTEXTS[problem]


def trial_line(task: TrialTask) -> dict:
    """:func:`run_trial` in a worker."""
    scene, roles, mj = _context(task.problem, task.plan)
    return run_trial(scene, task.plan, roles, task.trial, mj)


def worker_died(task: TrialTask, why: str) -> dict:
    """The line of a trial whose worker ended without one: a failure of its own kind."""
    return {"trial": task.trial.index, "vision": task.trial.vision, "perturb": [p.text() for p in task.trial.perturbations],
            "success": False, "failure": {"segment": None, "reason": "worker_died", "message": why}, "objects": {},
            "simulated_s": 0.0, "wall_s": 0.0}


def trial_lines(scene, plan, roles, trials: list[Trial], workers: Workers = Workers()) -> Iterator[dict]:
    """Every trial's line, in order: in this process with one local job, else each trial in
    a fresh process (``workers``: local processes or a Ray cluster)."""
    if workers.ray is None and workers.jobs <= 1:
        from manipulation.simulation import build_mujoco_model

        mj = build_mujoco_model(scene)
        return (run_trial(scene, plan, roles, trial, mj) for trial in trials)
    path = str(Path(scene.loaded.path).resolve())
    return run_each(trial_line, [TrialTask(path, plan, t) for t in trials], workers, worker_died)

"""Robustness measured: one plan, many executions with the real objects moved at random
within a range and the world disturbed at random during the run (``--disturb-range``),
the same draw in every mode, so that the rates compare trial by trial. The modes: open
loop (vision off), vision, and vision with recovery (``recovery.py``)."""

from __future__ import annotations

import math
from collections.abc import Iterable, Iterator
from dataclasses import dataclass
from pathlib import Path

import numpy as np
import pinocchio as pin

from manipulation.execution.disturbance import Disturbance, DisturbanceRange, random_disturbance
from manipulation.execution.executor import ExecutionOptions, execute
from manipulation.execution.perturbation import Perturbation, random_perturbation
from manipulation.execution.segments import classify
from manipulation.graph import compile_graph
from manipulation.parallel import Workers, run_each
from manipulation.scene import build_scene
from manipulation.spec import load_problem


MODES = {"open_loop": (False, False), "vision": (True, False), "recovery": (True, True)}  # mode -> (vision, recover)


@dataclass(frozen=True)
class Trial:
    index: int
    vision: bool
    perturbations: tuple[Perturbation, ...]
    disturbances: tuple[Disturbance, ...] = ()
    recover: bool = False

    @property
    def mode(self) -> str:
        return next(m for m, flags in MODES.items() if flags == (self.vision, self.recover))


def draw_trials(objects: Iterable[str], trials: int, shift: float, turn: float, seed: int,
                modes: tuple[bool, ...] | tuple[str, ...], disturb: tuple[DisturbanceRange, ...] = (),
                windows: list | None = None, first: int = 0) -> list[Trial]:
    """Trial k perturbs every object with the generator seeded ``seed + k``, then draws
    each of ``disturb`` for every object within the plan's segment ``windows``
    (:func:`~manipulation.execution.disturbance.segment_windows`), once per mode:
    ``modes`` names them (:data:`MODES`), or gives the vision flags (no recovery).
    ``first``: the index of the first trial (more trials of the same series)."""
    objects = list(objects)
    flags = [MODES[m] if isinstance(m, str) else (m, False) for m in modes]
    out = []
    for k in range(first, first + trials):
        rng = np.random.default_rng(seed + k)
        draw = tuple(random_perturbation(o, shift, turn, rng) for o in objects)
        events = tuple(random_disturbance(o, r, windows, rng) for r in disturb for o in objects)
        out.extend(Trial(k, vision, draw, events, recover) for vision, recover in flags)
    return out


OFF_SUPPORT = (0.02, 0.2)  # m, rad: the re-localization's tolerance (planning/relocalize.py), here on the true pose
STOPPED = ("unreachable", "not_seen", "planning_failed")  # failures after which the world may be in no state


def off_every_support(scene, q: np.ndarray) -> dict[str, str]:
    """The movable objects that the true configuration ``q`` (the simulator's, at rest)
    puts on no support: for every pair of one of its contact surfaces and a contact
    surface of another body, the two are tilted more than :data:`OFF_SUPPORT` from
    opposed, or its surface's centre is farther than that from the support's plane or
    outside the support's polygon by more than that. A placement of the graph needs one
    such pair parallel, opposed, in contact, the centre over the polygon
    (``graph/symbols.py``), and this takes every surface as a support, more than any
    graph allows: an object it names is in no state of any graph of the problem, so no
    plan reaches the goal from there, whatever the planner. Object -> why (the closest pair)."""
    data = scene.model.createData()
    pin.framesForwardKinematics(scene.model, data, q)
    out = {}
    for obj, spec in scene.problem.objects.items():
        if not spec.movable:
            continue
        best = (np.inf, "it declares no contact surface")
        for a in (s for s in scene.surfaces.values() if s.owner == obj):
            Ma = data.oMf[a.frame_id]
            centre, normal = Ma.act(a.centre), Ma.rotation @ a.normal
            for b in (s for s in scene.surfaces.values() if s.owner != obj):
                Mb = data.oMf[b.frame_id]
                up = Mb.rotation @ b.normal
                tilt = float(np.arccos(np.clip(-normal @ up, -1.0, 1.0)))
                local = Mb.actInv(centre)
                height = float(abs((local - b.centre) @ b.normal))
                outside = _outside_polygon(b, local)
                score = max(tilt / OFF_SUPPORT[1], height / OFF_SUPPORT[0], outside / OFF_SUPPORT[0])
                if score < best[0]:
                    best = (score, f"its '{a.name}' is {np.degrees(tilt):.0f} deg from lying on '{b.name}', "
                                   f"{1000 * height:.0f} mm off its plane, {1000 * outside:.0f} mm outside its polygon")
        if best[0] > 1.0:
            out[obj] = best[1]
    return out


def _outside_polygon(surface, p: np.ndarray) -> float:
    """How far the point ``p`` (in the surface's frame) projects outside its convex polygon
    (0 inside): the largest distance past one of its edges."""
    n = surface.normal
    v = surface.vertices
    worst = 0.0
    for k in range(len(v)):
        edge = v[(k + 1) % len(v)] - v[k]
        out = np.cross(edge, n)  # counter-clockwise about n: points out of the polygon
        worst = max(worst, float((p - v[k]) @ out / np.linalg.norm(out)))
    return worst


def _at_the_stop(scene, q: np.ndarray) -> dict:
    """What a run stopped by the recovery leaves: the objects on no support
    (:func:`off_every_support`) and where each movable object lies (x y z, quaternion x y z w)."""
    return {"off_support": off_every_support(scene, q),
            "final_poses": {o: [float(x) for x in q[info.idx_q:info.idx_q + 7]] for o, info in scene.objects.items()
                            if scene.problem.objects[o].movable}}


def run_trial(scene, plan, roles, trial: Trial, mj=None) -> dict:
    """One JSON line: the trial, its success, failure reason, final object errors and
    recoveries; for a run stopped as the recovery found the goal out of reach, the
    objects the simulator's world puts on no support at the end (``off_support``,
    :func:`off_every_support`): draws whose goal is infeasible for the problem."""
    end: list = [None]  # the simulated configuration after the last step
    options = ExecutionOptions(vision=trial.vision, perturbations=trial.perturbations, disturbances=trial.disturbances,
                               recover=trial.recover, on_step=lambda sim, t: end.__setitem__(0, sim.configuration()))
    report, _ = execute(scene, plan, roles, options, mj=mj)
    stopped = report.failure is not None and report.failure.reason in STOPPED
    return {
        "trial": trial.index,
        "mode": trial.mode,
        "vision": trial.vision,
        "perturb": [p.text() for p in trial.perturbations],
        "disturb": [d.text() for d in trial.disturbances],
        "recoveries": [{"cause": r["cause"], "outcome": r["outcome"], "added_s": r["added_s"], "planning_s": r["planning_s"]}
                       for r in report.recoveries],
        "success": report.success,
        "failure": None if report.failure is None else {"segment": report.failure.segment, "reason": report.failure.reason},
        "objects": {k: {"position_error": v.position_error, "angle_error": v.angle_error} for k, v in report.objects.items()},
        "holes_planned": sum(r.action == "grasp" and not scene.problem.objects[r.obj].movable for r in roles),
        "holes": {k: {"position_error": v.position_error, "axis_error": v.axis_error, "within_tolerance": v.within_tolerance}
                  for k, v in report.holes.items()},
        "simulated_s": report.simulated_s,
        "wall_s": report.wall_s,
        **(_at_the_stop(scene, end[0]) if stopped and isinstance(end[0], np.ndarray) else {}),
    }


SUMMARY_KEYS = {"vision": "vision_on", "open_loop": "vision_off", "recovery": "recovery"}


def summarize(lines: list[dict]) -> dict:
    """Success rate, final errors (median, worst over the objects) and recoveries per mode
    (keys ``vision_on``, ``vision_off``, ``recovery``)."""
    out: dict = {"summary": True, "trials": len({x["trial"] for x in lines})}
    for mode, key in SUMMARY_KEYS.items():
        rows = [x for x in lines if x.get("mode", "vision" if x["vision"] else "open_loop") == mode]
        if not rows:
            continue
        pos = [e["position_error"] for x in rows for e in x["objects"].values()]
        ang = [e["angle_error"] for x in rows for e in x["objects"].values()]
        reasons: dict[str, int] = {}
        for x in rows:
            if not x["success"]:
                r = x["failure"]["reason"] if x["failure"] else ("holes_missed" if x.get("holes") else "off_goal")
                reasons[r] = reasons.get(r, 0) + 1
        recoveries = [r for x in rows for r in x.get("recoveries", [])]
        added = [r["added_s"] for r in recoveries if r["outcome"] == "replanned"]
        out[key] = {
            "success_rate": sum(x["success"] for x in rows) / len(rows),
            "runs": len(rows),
            "position_error_median": float(np.median(pos)) if pos else None,
            "position_error_max": float(np.max(pos)) if pos else None,
            "angle_error_median_deg": math.degrees(float(np.median(ang))) if ang else None,
            "angle_error_max_deg": math.degrees(float(np.max(ang))) if ang else None,
            "failures": reasons,
            "realtime_factor": sum(x["simulated_s"] for x in rows) / max(sum(x["wall_s"] for x in rows), 1e-9),
            "recoveries": len(recoveries),
            "recovered_runs": sum(bool(x.get("recoveries")) and x["success"] for x in rows),
            "added_s_median": float(np.median(added)) if added else None,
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
    return {"trial": task.trial.index, "mode": task.trial.mode, "vision": task.trial.vision,
            "perturb": [p.text() for p in task.trial.perturbations], "disturb": [d.text() for d in task.trial.disturbances],
            "recoveries": [], "success": False, "failure": {"segment": None, "reason": "worker_died", "message": why}, "objects": {},
            "holes": {},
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

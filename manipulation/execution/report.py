"""The execution report: versioned JSON of what happened, segment by segment, and how
far every object ended from its goal.

``success``: every object of the goal within :data:`POSITION_TOLERANCE` and
:data:`ANGLE_TOLERANCE` of its goal pose, nothing dropped, no segment failed."""

from __future__ import annotations

import math
from dataclasses import asdict, dataclass, field

import numpy as np
import pinocchio as pin

REPORT_FORMAT = "manip-execution-report/1"
POSITION_TOLERANCE = 0.005  # m
ANGLE_TOLERANCE = math.radians(3.0)


@dataclass
class SegmentRecord:
    index: int
    transition: str
    kind: str
    start: float  # s, simulated time the segment's stack took over
    planned_start: float  # s, when its planned motion begins (after a gripper's settling)
    planned_end: float
    end: float | None = None  # completion time
    tracking_max: float = 0.0  # rad, |q - q*(t)| over the robot joints
    tracking_sq: float = 0.0
    steps: int = 0
    task_errors: dict[str, dict[str, float]] = field(default_factory=dict)  # at completion
    vision: dict[str, str] = field(default_factory=dict)  # object -> source at completion
    roots: dict[str, dict[str, float]] = field(default_factory=dict)  # robot -> its floating root's figures (``bases.py``)

    def add_tracking(self, e: float) -> None:
        self.tracking_max = max(self.tracking_max, e)
        self.tracking_sq += e * e
        self.steps += 1

    def to_dict(self) -> dict:
        d = {k: v for k, v in asdict(self).items() if k not in ("tracking_sq", "steps", "tracking_max")}
        d["planned_duration"] = self.planned_end - self.planned_start
        d["duration"] = None if self.end is None else self.end - self.start
        d["extra_time"] = None if self.end is None else max(0.0, self.end - self.planned_end)
        d["tracking_error"] = {"max": self.tracking_max, "rms": math.sqrt(self.tracking_sq / max(self.steps, 1))}
        return d


@dataclass(frozen=True)
class Failure:
    """Why execution stopped: the segment and task that failed, and a message."""

    segment: int
    transition: str
    task: str | None
    reason: str  # 'dropped', 'grasp_missed', 'limit', 'timeout', 'marker_lost', 'base_collision', 'fall', 'balance',
    # 'foot_slip'; with recovery 'unreachable', 'not_seen', 'planning_failed', 'recovery_exhausted'
    message: str


@dataclass(frozen=True)
class ObjectResult:
    position_error: float  # m
    angle_error: float  # rad
    dropped: bool

    @property
    def within_tolerance(self) -> bool:
        return self.position_error <= POSITION_TOLERANCE and self.angle_error <= ANGLE_TOLERANCE and not self.dropped


HOLE_POSITION_TOLERANCE = 0.001  # m: a drilled hole
HOLE_ANGLE_TOLERANCE = math.radians(1.0)


@dataclass(frozen=True)
class HoleResult:
    """A visited handle at the bottom of the insertion, in the simulated world's truth:
    the tool tip's distance to the handle frame's origin and the angle between the tool's
    axis and the handle's (x) axis."""

    position_error: float  # m
    axis_error: float  # rad

    @property
    def within_tolerance(self) -> bool:
        return self.position_error <= HOLE_POSITION_TOLERANCE and self.axis_error <= HOLE_ANGLE_TOLERANCE


def hole_error(tool: pin.SE3, hole: pin.SE3) -> HoleResult:
    """The :class:`HoleResult` of a tool frame on a handle frame (x: the axis)."""
    cos = float(np.clip(tool.rotation[:, 0] @ hole.rotation[:, 0], -1.0, 1.0))
    return HoleResult(float(np.linalg.norm(tool.translation - hole.translation)), math.acos(cos))


def pose_error(actual: pin.SE3, goal: pin.SE3) -> tuple[float, float]:
    """Position (m) and rotation angle (rad) between two poses."""
    return (float(np.linalg.norm(actual.translation - goal.translation)),
            float(np.linalg.norm(pin.log3(goal.rotation.T @ actual.rotation))))


def task_error_summary(e: np.ndarray, rows: np.ndarray | None = None) -> dict[str, float]:
    """Position (m) and orientation (rad) norms of a relative-pose error whose components
    ``rows`` of (linear, angular) are ``e``; the plain norm of any other error."""
    if rows is None:
        return {"norm": float(np.linalg.norm(e))}
    full = np.zeros(6)
    full[rows] = e
    return {"position": float(np.linalg.norm(full[:3])), "orientation": float(np.linalg.norm(full[3:]))}


@dataclass
class ExecutionReport:
    plan: str
    problem: str
    problem_sha256: str
    vision: bool
    solver: str
    perturbations: list[dict]
    segments: list[SegmentRecord] = field(default_factory=list)
    objects: dict[str, ObjectResult] = field(default_factory=dict)
    holes: dict[str, HoleResult] = field(default_factory=dict)  # a visit task's handles, in the order visited
    failure: Failure | None = None
    simulated_s: float = 0.0
    wall_s: float = 0.0
    max_limit_violation: float = 0.0  # rad or m past a joint's position limit (0: never crossed)
    max_command_jump: float = 0.0  # rad/s, largest change of the command between two steps
    boundary_command_jump: float = 0.0  # the same, at segment boundaries only
    perception: dict = field(default_factory=dict)
    disturbances: list[dict] = field(default_factory=list)  # what happened to the world: time and what
    recoveries: list[dict] = field(default_factory=list)  # recovery.RecoveryRecord of each recovery
    localization: list[dict] = field(default_factory=list)  # parts that are not movable, measured before the run
    replan_s: float | None = None  # the plan made again from the measured world, in that time

    @property
    def success(self) -> bool:
        results = list(self.objects.values()) + list(self.holes.values())
        return self.failure is None and bool(results) and all(r.within_tolerance for r in results)

    def to_dict(self) -> dict:
        return {
            "format": REPORT_FORMAT,
            "plan": self.plan,
            "problem": self.problem,
            "problem_sha256": self.problem_sha256,
            "success": self.success,
            "failure": None if self.failure is None else asdict(self.failure),
            "vision": self.vision,
            "solver": self.solver,
            "perturbations": self.perturbations,
            "tolerance": {"position": POSITION_TOLERANCE, "angle": ANGLE_TOLERANCE},
            "objects": {k: {**asdict(v), "within_tolerance": v.within_tolerance} for k, v in self.objects.items()},
            "holes": {k: {**asdict(v), "within_tolerance": v.within_tolerance} for k, v in self.holes.items()},
            "hole_tolerance": {"position": HOLE_POSITION_TOLERANCE, "angle": HOLE_ANGLE_TOLERANCE},
            "simulated_s": self.simulated_s,
            "wall_s": self.wall_s,
            "realtime_factor": self.simulated_s / self.wall_s if self.wall_s > 0 else None,
            "max_limit_violation": self.max_limit_violation,
            "max_command_jump": self.max_command_jump,
            "boundary_command_jump": self.boundary_command_jump,
            "perception": self.perception,
            "disturbances": self.disturbances,
            "recoveries": self.recoveries,
            "localization": self.localization,
            "replan_s": self.replan_s,
            "segments": [s.to_dict() for s in self.segments],
        }

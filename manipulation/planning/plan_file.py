"""The plan file: versioned JSON that later stages (and other tools) read back.

A plan is a sequence of segments, one per transition of the constraint graph taken. A
segment's path is piecewise geodesic: between two consecutive waypoints it is
``pinocchio.interpolate(model, q_k, q_{k+1}, s)``, s in [0, 1] (straight on the Lie
group), so any tool holding the composite model rebuilds it exactly; ``times`` says when
each waypoint is reached (each segment starts and ends at rest, at time 0 of its own).

The text is deterministic: the same plan gives the same bytes (floats are written with
``repr``, which round-trips), so a seeded planner writes the same file twice, timings aside.
"""

from __future__ import annotations

import hashlib
import json
from dataclasses import dataclass
from pathlib import Path
from typing import TYPE_CHECKING, Literal

import numpy as np
from pydantic import BaseModel, ConfigDict, Field, ValidationError, model_validator

from manipulation.errors import ManipError
from manipulation.io import read_json, write_atomic

if TYPE_CHECKING:
    from manipulation.graph import ConstraintGraph
    from manipulation.scene import Scene

FORMAT = "manip-plan/1"


class PlanFileError(ManipError):
    """A plan file cannot be read back (not JSON, another format, inconsistent sizes)."""

    exit_code = 2


class SegmentModel(BaseModel):
    model_config = ConfigDict(extra="forbid", frozen=True, allow_inf_nan=False)

    transition: str
    from_state: str
    to_state: str
    waypoints: list[list[float]] = Field(min_length=1, description="full composite configurations (layout order)")
    times: list[float] = Field(description="seconds from the segment's start (0), one per waypoint, increasing")

    @model_validator(mode="after")
    def _consistent(self) -> "SegmentModel":
        if len(self.times) != len(self.waypoints):
            raise ValueError(f"'times' has {len(self.times)} values for {len(self.waypoints)} waypoints")
        if self.times[0] != 0:
            raise ValueError(f"times[0] is {self.times[0]!r}: a segment starts at time 0")
        late = next((k for k in range(1, len(self.times)) if not self.times[k] > self.times[k - 1]), None)
        if late is not None:
            raise ValueError(f"times[{late}] = {self.times[late]!r} is not after times[{late - 1}] = {self.times[late - 1]!r}: "
                             "times increase along a segment")
        return self


class PlanModel(BaseModel):
    """What a plan file holds (see the module docstring)."""

    model_config = ConfigDict(extra="forbid", frozen=True, allow_inf_nan=False)

    format: Literal["manip-plan/1"]
    problem: str = Field(description="path of the problem file, as given to 'manip plan'")
    problem_sha256: str
    seed: int
    planner: str
    solve_s: float = Field(description="planning time (s), shortcuts included")
    total_s: float = Field(description="wall time of the whole command (s)")
    layout: list[str] = Field(description="configuration variable names in order")
    segments: list[SegmentModel]

    @model_validator(mode="after")
    def _sizes(self) -> "PlanModel":
        n = len(self.layout)
        for i, s in enumerate(self.segments):
            for k, q in enumerate(s.waypoints):
                if len(q) != n:
                    raise ValueError(f"segment {i} ('{s.transition}'), waypoints[{k}]: {len(q)} values, and the layout has {n}")
        return self


@dataclass(frozen=True)
class Segment:
    """One transition taken: waypoints (k x nq) and their times (k,), seconds."""

    transition: str
    from_state: str
    to_state: str
    waypoints: np.ndarray
    times: np.ndarray

    def with_path(self, waypoints: np.ndarray, times: np.ndarray | None = None) -> "Segment":
        w = np.asarray(waypoints, dtype=float)
        t = np.zeros(len(w)) if times is None else np.asarray(times, dtype=float)
        return Segment(self.transition, self.from_state, self.to_state, w, t)


@dataclass(frozen=True)
class Plan:
    problem: str
    problem_sha256: str
    seed: int
    planner: str
    solve_s: float
    total_s: float
    layout: tuple[str, ...]
    segments: tuple[Segment, ...]

    @property
    def configurations(self) -> np.ndarray:
        """Every waypoint of every segment, in order (n x nq)."""
        return np.vstack([s.waypoints for s in self.segments])


def file_sha256(path: str | Path) -> str:
    return hashlib.sha256(Path(path).read_bytes()).hexdigest()


def plan_to_dict(plan: Plan) -> dict:
    return {
        "format": FORMAT,
        "problem": plan.problem,
        "problem_sha256": plan.problem_sha256,
        "seed": plan.seed,
        "planner": plan.planner,
        "solve_s": round(plan.solve_s, 6),
        "total_s": round(plan.total_s, 6),
        "layout": list(plan.layout),
        "segments": [
            {
                "transition": s.transition,
                "from_state": s.from_state,
                "to_state": s.to_state,
                "waypoints": [[float(x) for x in q] for q in s.waypoints],
                "times": [float(t) for t in s.times],
            }
            for s in plan.segments
        ],
    }


def plan_to_text(plan: Plan) -> str:
    """Deterministic JSON: one waypoint per line, so that diffs stay readable."""
    d = plan_to_dict(plan)
    segments = d.pop("segments")
    head = json.dumps(d, indent=1)[:-2]
    parts = []
    for s in segments:
        waypoints = ",\n    ".join(json.dumps(q) for q in s["waypoints"])
        parts.append(
            "  {\"transition\": " + json.dumps(s["transition"])
            + ", \"from_state\": " + json.dumps(s["from_state"])
            + ", \"to_state\": " + json.dumps(s["to_state"])
            + ",\n   \"times\": " + json.dumps(s["times"])
            + ",\n   \"waypoints\": [\n    " + waypoints + "]}"
        )
    return head + ",\n \"segments\": [\n" + ",\n".join(parts) + "]\n}\n"


def write_plan(path: str | Path, plan: Plan) -> None:
    """Write atomically: a reader never sees a partial plan."""
    write_atomic(path, plan_to_text(plan))


def _error_text(err: dict, raw: object) -> str:
    """The first validation error, naming the segment (index and transition) and the field."""
    loc = list(err["loc"])
    msg = err["msg"].removeprefix("Value error, ")
    if len(loc) >= 2 and loc[0] == "segments" and isinstance(loc[1], int):
        segment = raw["segments"][loc[1]] if isinstance(raw, dict) else None  # type: ignore[index]
        name = segment.get("transition") if isinstance(segment, dict) else None
        field = "".join(f"[{x}]" if isinstance(x, int) else f".{x}" for x in loc[2:]).lstrip(".")
        head = f"segment {loc[1]}" + (f" ('{name}')" if isinstance(name, str) else "")
        return f"{head}{', ' + field if field else ''}: {msg}"
    where = ".".join(str(x) for x in loc)
    return f"{where}: {msg}" if where else msg


def check_plan_fits(plan: Plan, plan_path: str | Path, scene: "Scene", graph: "ConstraintGraph",
                    joint_limits: bool = True) -> None:
    """:class:`PlanFileError` unless ``plan`` has the scene's layout, every segment is a
    transition of ``graph`` between the states it names, and every waypoint is a
    configuration (unit quaternions; robot joints within their limits unless
    ``joint_limits`` is false): what a hand-edited or foreign plan gets wrong, refused
    before anything is sampled."""
    names = scene.variable_names()
    if list(plan.layout) != names:
        k = next((k for k, (a, b) in enumerate(zip(plan.layout, names)) if a != b), min(len(plan.layout), len(names)))
        ours, theirs = (f"'{x[k]}'" if k < len(x) else "nothing" for x in (plan.layout, names))
        raise PlanFileError(
            f"{plan_path}: the plan's layout ({len(plan.layout)} variables) is not the problem's ({len(names)}): layout[{k}] "
            f"is {ours} in the plan and {theirs} in the problem; it was planned for another problem. Re-plan with 'manip plan'.")
    if not plan.segments:
        raise PlanFileError(f"{plan_path}: the plan has no segment. Re-plan with 'manip plan'.")
    transitions = {t.name: t for t in graph.transitions}
    for k, seg in enumerate(plan.segments):
        t = transitions.get(seg.transition)
        if t is None:
            raise PlanFileError(f"{plan_path}: segment {k}: transition '{seg.transition}' is not in the problem's constraint graph "
                                "('manip graph' lists them). Re-plan with 'manip plan'.")
        for field, state in (("from_state", t.source), ("to_state", t.target)):
            if getattr(seg, field) != state:
                raise PlanFileError(f"{plan_path}: segment {k} ('{seg.transition}'): {field} is '{getattr(seg, field)}', and the "
                                    f"transition goes {'from' if field == 'from_state' else 'to'} '{state}'. "
                                    "Re-plan with 'manip plan'.")
        for i, q in enumerate(seg.waypoints):
            problem = not_unit(scene, q) or (outside_limits(scene, q) if joint_limits else None)
            if problem is not None:
                raise PlanFileError(f"{plan_path}: segment {k} ('{seg.transition}'), waypoints[{i}]: {problem}. "
                                    "Re-plan with 'manip plan'.")


LIMIT_TOLERANCE = 1e-6  # the planners clamp to the limits; what is further out was edited
NORM_TOLERANCE = 1e-6


def not_unit(scene: "Scene", q: np.ndarray) -> str | None:
    """Which quaternion (or continuous joint's cos, sin) of ``q`` is not of norm 1, if one is."""
    names = scene.variable_names()
    for joint in scene.model.joints[1:]:
        if joint.nq == joint.nv:
            continue
        # a free-flyer ends with its quaternion, a planar root (x, y, cos, sin) and a
        # continuous joint (cos, sin) with their angle's pair
        end = joint.idx_q + joint.nq
        unit = slice(end - 4, end) if joint.nq == 7 else slice(end - 2, end)
        norm = float(np.linalg.norm(q[unit]))
        if abs(norm - 1) > NORM_TOLERANCE:
            return f"{', '.join(names[unit])} have norm {norm:.6g}, and they are a unit quaternion (or cos, sin)"
    return None


def outside_limits(scene: "Scene", q: np.ndarray) -> str | None:
    """Which robot joint of ``q`` is outside its limits, if one is."""
    model, robot = scene.model, scene.robot_slice()
    lo, hi = model.lowerPositionLimit[robot], model.upperPositionLimit[robot]
    out = np.flatnonzero((q[robot] < lo - LIMIT_TOLERANCE) | (q[robot] > hi + LIMIT_TOLERANCE))
    if not len(out):
        return None
    i = int(out[0]) + robot.start
    return (f"{scene.variable_names()[i]} = {float(q[i])!r} is outside its limits "
            f"[{model.lowerPositionLimit[i]:g}, {model.upperPositionLimit[i]:g}]")


def read_plan(path: str | Path) -> Plan:
    """Read a plan file back; :class:`PlanFileError` naming what is wrong otherwise."""
    path = Path(path)
    raw = read_json(path, PlanFileError, "plan file", f"Write one with 'manip plan PROBLEM -o {path.name}'.")
    if isinstance(raw, dict) and raw.get("format") not in (None, FORMAT):
        raise PlanFileError(f"{path}: plan format '{raw.get('format')}' is not supported (this version reads '{FORMAT}'). Re-plan with this version of manip.")
    try:
        m = PlanModel.model_validate(raw)
    except ValidationError as e:
        raise PlanFileError(f"{path}: invalid plan file: {_error_text(e.errors()[0], raw)}. Plan files are written by "
                            "'manip plan'; re-plan rather than edit one.") from None
    return Plan(
        m.problem, m.problem_sha256, m.seed, m.planner, m.solve_s, m.total_s, tuple(m.layout),
        tuple(Segment(s.transition, s.from_state, s.to_state, np.array(s.waypoints, dtype=float), np.array(s.times, dtype=float)) for s in m.segments),
    )

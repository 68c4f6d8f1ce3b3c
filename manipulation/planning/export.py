r"""A plan for other tools: ROS-style ``trajectory_msgs/JointTrajectory`` per robot in
JSON, and an MCAP file Foxglove plays (joint states, link and object transforms, the
geometry, the segment and graph state at each moment).

Both read the plan's own timeline: segment :math:`k` starts when segment :math:`k-1`
ends (no pause for the grippers, which ``manip execute`` adds), between knots the path
is the geodesic ``pinocchio.interpolate`` of the plan file. Every segment starts and ends
at rest; inside one, the velocity at knot :math:`i` is that of the parabola through the
knots :math:`i-1, i, i+1`,

.. math:: \dot q_i = \frac{h_i\, d_{i-1} + h_{i-1}\, d_i}{h_{i-1} + h_i}, \qquad
          d_i = \frac{q_{i+1} \ominus q_i}{h_i}, \quad h_i = t_{i+1} - t_i,

exact on the constant-acceleration phases of ``planning.timing``'s profiles."""

from __future__ import annotations

from dataclasses import dataclass
from pathlib import Path

import numpy as np
import pinocchio as pin

from manipulation.planning.plan_file import Plan, PlanFileError

TRAJECTORY_FORMAT = "manip-joint-trajectory/1"
MCAP_RATE = 50.0  # Hz: samples of a plan's MCAP


@dataclass(frozen=True)
class Timeline:
    """The plan's knots on one clock: strictly increasing ``times`` (N,), composite
    ``configs`` (N, nq), knot ``velocities`` (N, nv), the ``segment`` of each knot (N,)
    and each segment's ``(start, end)``."""

    times: np.ndarray
    configs: np.ndarray
    velocities: np.ndarray
    segment: np.ndarray
    spans: tuple[tuple[float, float], ...]

    @property
    def duration(self) -> float:
        return float(self.times[-1])

    def sample(self, model: pin.Model, t: float) -> tuple[np.ndarray, np.ndarray, int]:
        """``(q, v, segment)`` at ``t`` s: geodesic between knots, velocities linear."""
        t = min(max(t, 0.0), self.duration)
        i = min(int(np.searchsorted(self.times, t, side="right")) - 1, len(self.times) - 2)
        if i < 0:  # a plan of one knot
            return self.configs[0].copy(), np.zeros(model.nv), int(self.segment[0])
        s = (t - self.times[i]) / (self.times[i + 1] - self.times[i])
        q = pin.interpolate(model, self.configs[i], self.configs[i + 1], s)
        v = (1 - s) * self.velocities[i] + s * self.velocities[i + 1]
        return q, v, int(self.segment[i + 1] if s > 0 else self.segment[i])


def plan_timeline(model: pin.Model, plan: Plan) -> Timeline:
    """The plan's segments one after the other; a knot at the time of the one before it
    (a segment's first, which is the previous one's last) is dropped."""
    if not plan.segments:
        raise PlanFileError("the plan has no segment: there is no motion to export. Re-plan with 'manip plan'.")
    times, configs, segment, rest, spans = [], [], [], [], []
    offset = 0.0
    for k, seg in enumerate(plan.segments):
        t = np.asarray(seg.times, dtype=float) + offset
        spans.append((float(t[0]), float(t[-1])))
        for j, (tj, q) in enumerate(zip(t, seg.waypoints)):
            if times and tj <= times[-1]:
                continue
            times.append(float(tj))
            configs.append(np.asarray(q, dtype=float))
            segment.append(k)
            rest.append(j == len(t) - 1)
        rest[-1] = True  # a segment ends at rest, whichever knot stands for its end
        offset = float(t[-1])
    rest[0] = True
    times, configs = np.array(times), np.array(configs)
    return Timeline(times, configs, knot_velocities(model, times, configs, np.array(rest)), np.array(segment), tuple(spans))


def knot_velocities(model: pin.Model, times: np.ndarray, configs: np.ndarray, rest: np.ndarray) -> np.ndarray:
    """Velocities (N, nv) at the knots (module docstring); zero where ``rest``."""
    v = np.zeros((len(times), model.nv))
    if len(times) < 3:
        return v
    h = np.diff(times)
    d = np.array([pin.difference(model, a, b) for a, b in zip(configs[:-1], configs[1:])]) / h[:, None]
    v[1:-1] = (h[1:, None] * d[:-1] + h[:-1, None] * d[1:]) / (h[:-1] + h[1:])[:, None]
    v[rest] = 0.0
    return v


def duration_message(t: float) -> dict[str, int]:
    """``builtin_interfaces/Duration`` of ``t`` s."""
    ns = int(round(t * 1e9))
    return {"sec": ns // 1_000_000_000, "nanosec": ns % 1_000_000_000}


def robot_joint_values(model: pin.Model, joints: tuple[str, ...], configs: np.ndarray,
                       velocities: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """Positions and velocities (N, n_joints) of the 1-dof ``joints``; a continuous
    joint's (cos, sin) becomes its angle, unwrapped along the trajectory."""
    positions, rates = [], []
    for name in joints:
        j = model.joints[model.getJointId(name)]
        if j.nq == 2:
            positions.append(np.unwrap(np.arctan2(configs[:, j.idx_q + 1], configs[:, j.idx_q])))
        else:
            positions.append(configs[:, j.idx_q])
        rates.append(velocities[:, j.idx_v])
    return np.array(positions).T, np.array(rates).T


def joint_trajectories(scene, plan: Plan, plan_path: str = "") -> dict:
    """The plan as one ROS ``trajectory_msgs/JointTrajectory`` per robot (its URDF joint
    names, unprefixed) with the segments' times, as a JSON-ready dict."""
    timeline = plan_timeline(scene.model, plan)
    stamps = [duration_message(t) for t in timeline.times]
    trajectories = {}
    for robot, joints in scene.robots.items():
        q, v = robot_joint_values(scene.model, joints, timeline.configs, timeline.velocities)
        trajectories[robot] = {
            "header": {"stamp": {"sec": 0, "nanosec": 0}, "frame_id": ""},
            "joint_names": [j.split("/", 1)[1] for j in joints],
            "points": [{"positions": qi.tolist(), "velocities": vi.tolist(), "accelerations": [], "effort": [],
                        "time_from_start": st} for qi, vi, st in zip(q, v, stamps)],
        }
    return {"format": TRAJECTORY_FORMAT, "plan": plan_path, "problem": plan.problem,
            "segments": segment_table(plan, timeline), "trajectories": trajectories}


def segment_table(plan: Plan, timeline: Timeline) -> list[dict]:
    """Each segment's transition, graph states and times on the timeline."""
    return [{"index": k, "transition": s.transition, "from_state": s.from_state, "to_state": s.to_state,
             "start": a, "end": b} for k, (s, (a, b)) in enumerate(zip(plan.segments, timeline.spans))]


SEGMENT_SCHEMA = {"index": {"type": "integer"}, "transition": {"type": "string"}, "from_state": {"type": "string"},
                  "to_state": {"type": "string"}, "start": {"type": "number"}, "end": {"type": ["number", "null"]}}


def robot_joint_names(scene) -> list[str]:
    return [j for joints in scene.robots.values() for j in joints]


def write_plan_mcap(path: str | Path, scene, plan: Plan, rate: float = MCAP_RATE) -> int:
    """Write the plan's MCAP (``rate`` samples per second, its end included); returns
    the number of samples."""
    from manipulation.foxglove_log import McapLog, frame_transforms, joint_states, json_schema
    from manipulation.scene.entities import body_frames, frame_poses, scene_update

    timeline = plan_timeline(scene.model, plan)
    samples = np.append(np.arange(0.0, timeline.duration, 1.0 / rate), timeline.duration)
    names = robot_joint_names(scene)
    frames = body_frames(scene)
    data = scene.model.createData()
    schema = json_schema("manip.Segment", SEGMENT_SCHEMA)
    segments = segment_table(plan, timeline)
    with McapLog(path) as log:
        log.log("/scene", scene_update(scene), 0.0)
        for s in segments:
            log.log_json("/plan/segment", "manip.Segment", schema, s, s["start"])
        for t in samples:
            q, v, _ = timeline.sample(scene.model, float(t))
            positions, velocities = robot_joint_values(scene.model, tuple(names), q[None], v[None])
            log.log("/joint_states", joint_states(t, names, positions[0], velocities[0]), t)
            log.log("/tf", frame_transforms(t, frame_poses(scene, data, q, frames)), t)
    return len(samples)

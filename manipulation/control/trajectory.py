"""Time references of the tasks: the planned joint trajectory of a segment, and pose
references T*(t) with their feed-forward twist."""

from __future__ import annotations

from dataclasses import dataclass, field
from typing import Protocol

import numpy as np
import pinocchio as pin


@dataclass(frozen=True)
class JointTrajectory:
    r"""A planned trajectory of the composite configuration: waypoints ``configs`` (K, nq)
    at increasing ``times`` (K,).

    Between waypoints, :math:`q^*(t)` is the geodesic interpolation
    ``pin.interpolate(q_i, q_{i+1}, s)``; :math:`\dot q^*(t)` interpolates linearly the
    waypoint velocities ``velocities`` (K, nv), so that the feed-forward is continuous.
    Without them, a waypoint's velocity is the mean of its two adjacent segments'
    ``difference(q_i, q_{i+1}) / dt`` and the ends are at rest, as a planned segment is.
    Outside ``[times[0], times[-1]]`` the reference holds its end at rest. Times may
    repeat (a segment not yet timed): waypoints sharing a time collapse onto the last.
    """

    model: pin.Model = field(repr=False)
    times: np.ndarray
    configs: np.ndarray
    velocities: np.ndarray
    _last: dict = field(default_factory=dict, repr=False, compare=False)

    @classmethod
    def from_waypoints(cls, model: pin.Model, times, configs, velocities=None) -> JointTrajectory:
        times = np.asarray(times, dtype=float)
        configs = np.atleast_2d(np.asarray(configs, dtype=float))
        if times.ndim != 1 or len(times) != len(configs) or configs.shape[1] != model.nq:
            raise ValueError(f"a trajectory needs times (K,) and configs (K, {model.nq}); got {times.shape} and {configs.shape}")
        if np.any(np.diff(times) < 0):
            raise ValueError("trajectory times must not decrease")
        # waypoints at the same time as the next one (a path not yet timed, a pause of
        # zero length) collapse onto the last of them
        keep = np.append(np.diff(times) > 0, True)
        times, configs = times[keep], configs[keep]
        if velocities is not None:
            velocities = np.asarray(velocities, dtype=float)[keep] if len(keep) == len(velocities) else velocities
        if velocities is None:
            velocities = _waypoint_velocities(model, times, configs)
        velocities = np.asarray(velocities, dtype=float)
        if velocities.shape != (len(times), model.nv):
            raise ValueError(f"trajectory velocities must be (K, {model.nv}), got {velocities.shape}")
        return cls(model, times, configs, velocities)

    @classmethod
    def constant(cls, model: pin.Model, q: np.ndarray, start: float = 0.0, end: float = 0.0) -> JointTrajectory:
        """Stay at ``q`` from ``start`` to ``end``."""
        times = [start] if end <= start else [start, end]
        return cls.from_waypoints(model, times, np.tile(q, (len(times), 1)))

    @property
    def start(self) -> float:
        return float(self.times[0])

    @property
    def end(self) -> float:
        return float(self.times[-1])

    def sample(self, t: float) -> tuple[np.ndarray, np.ndarray]:
        """:math:`(q^*(t), \\dot q^*(t))`, composite (nq,) and (nv,), read-only: every
        task of a control step samples the same time, so the last sample is kept."""
        last = self._last.get("sample")
        if last is not None and last[0] == t:
            return last[1]
        q, v = self._sample(t)
        q.flags.writeable = False
        v.flags.writeable = False
        self._last["sample"] = (t, (q, v))
        return q, v

    def _sample(self, t: float) -> tuple[np.ndarray, np.ndarray]:
        if t < self.times[0] or len(self.times) == 1:
            return self.configs[0].copy(), np.zeros(self.model.nv)
        if t > self.times[-1]:
            return self.configs[-1].copy(), np.zeros(self.model.nv)
        i = min(int(np.searchsorted(self.times, t, side="right")) - 1, len(self.times) - 2)
        s = (t - self.times[i]) / (self.times[i + 1] - self.times[i])
        q = pin.interpolate(self.model, self.configs[i], self.configs[i + 1], s)
        v = (1.0 - s) * self.velocities[i] + s * self.velocities[i + 1]
        return q, v

    def describe(self) -> dict:
        return {"type": "planned", "waypoints": len(self.times), "start": self.start, "end": self.end}


def _waypoint_velocities(model: pin.Model, times: np.ndarray, configs: np.ndarray) -> np.ndarray:
    v = np.zeros((len(times), model.nv))
    if len(times) < 3:
        return v
    seg = np.array([pin.difference(model, configs[i], configs[i + 1]) / (times[i + 1] - times[i])
                    for i in range(len(times) - 1)])
    v[1:-1] = 0.5 * (seg[:-1] + seg[1:])
    return v


class PoseReference(Protocol):
    """A pose reference :math:`T^*(t)` and its body twist :math:`V^* = T^{*-1}\\dot T^*`."""

    def __call__(self, t: float) -> tuple[pin.SE3, np.ndarray]: ...

    def describe(self) -> dict: ...


@dataclass(frozen=True)
class ConstantPose:
    pose: pin.SE3

    def __call__(self, t: float) -> tuple[pin.SE3, np.ndarray]:
        return self.pose, np.zeros(6)

    def describe(self) -> dict:
        return {"type": "constant", "xyz_quat": pin.SE3ToXYZQUAT(self.pose).tolist()}


@dataclass(frozen=True)
class PoseInterpolation:
    r"""From ``begin`` at ``start`` to ``finish`` at ``end`` along the SE(3) geodesic with a
    minimum-jerk timing :math:`s(\tau) = 10\tau^3 - 15\tau^4 + 6\tau^5`:

    .. math:: T^*(t) = T_0 \exp(s\,\xi), \quad \xi = \log_6(T_0^{-1} T_1), \quad V^* = \dot s\,\xi
    """

    begin: pin.SE3
    finish: pin.SE3
    start: float
    end: float

    def __call__(self, t: float) -> tuple[pin.SE3, np.ndarray]:
        xi = pin.log6(self.begin.inverse() * self.finish).vector
        duration = self.end - self.start
        tau = min(max((t - self.start) / duration, 0.0), 1.0) if duration > 0 else 1.0
        s = tau**3 * (10 - 15 * tau + 6 * tau**2)
        ds = 30 * tau**2 * (1 - tau) ** 2 / duration if 0 < tau < 1 else 0.0
        return self.begin * pin.exp6(s * xi), ds * xi

    def describe(self) -> dict:
        return {"type": "interpolation", "start": self.start, "end": self.end,
                "begin_xyz_quat": pin.SE3ToXYZQUAT(self.begin).tolist(),
                "finish_xyz_quat": pin.SE3ToXYZQUAT(self.finish).tolist()}


@dataclass(frozen=True)
class PlannedRelativePose:
    r"""The relative pose of frame b in frame a along a planned trajectory, so that the
    transition task and the posture task agree wherever the world is as planned:

    .. math::
        T^*(t) = {}^oM_a(q^*(t))^{-1}\,{}^oM_b(q^*(t)), \qquad
        V^* = \left(J_b(q^*) - \mathrm{Ad}_{T^{*-1}} J_a(q^*)\right)\dot q^*(t)

    with LOCAL Jacobians over the whole composite velocity (planned object motion counts).
    """

    trajectory: JointTrajectory
    frame_a: int
    frame_b: int
    data: pin.Data = field(repr=False, compare=False)

    @classmethod
    def along(cls, trajectory: JointTrajectory, frame_a: int, frame_b: int) -> PlannedRelativePose:
        return cls(trajectory, frame_a, frame_b, trajectory.model.createData())

    def __call__(self, t: float) -> tuple[pin.SE3, np.ndarray]:
        model, data = self.trajectory.model, self.data
        q, v = self.trajectory.sample(t)
        pin.computeJointJacobians(model, data, q)
        pin.updateFramePlacements(model, data)
        M = data.oMf[self.frame_a].actInv(data.oMf[self.frame_b])
        if not np.any(v):
            return M, np.zeros(6)
        Ja = pin.getFrameJacobian(model, data, self.frame_a, pin.LOCAL)
        Jb = pin.getFrameJacobian(model, data, self.frame_b, pin.LOCAL)
        return M, (Jb - M.inverse().action @ Ja) @ v

    def describe(self) -> dict:
        return {"type": "planned_relative_pose", **{k: v for k, v in self.trajectory.describe().items() if k != "type"}}

"""Posture task: follow the planned joint trajectory of the segment."""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
import pinocchio as pin

from manipulation.control.gains import Gain
from manipulation.control.state import ControlState
from manipulation.control.tasks.base import Task
from manipulation.control.trajectory import JointTrajectory


@dataclass(frozen=True)
class PostureTask(Task):
    r"""Robot part of :math:`e = q \ominus q^*(t)` (``pin.difference(q*, q)``), with the
    planned velocity as feed-forward.

    .. math::
        e = \left[q^*(t)^{-1} q\right]_r, \qquad
        J = \left[\frac{\partial (q^* \ominus q)}{\partial q}\right]_{rr}, \qquad
        \dot e^* \approx \dot q^*_r(t)

    For revolute and prismatic joints :math:`e = q - q^*` and :math:`J = I`.
    """

    name: str
    trajectory: JointTrajectory
    gain: Gain
    weight: float = 1.0
    tolerance: float | None = 0.05  # rad, norm over the robot joints; None: not a completion criterion
    # velocity indices left out of completion: joints a level above holds off the plan (a head the gaze turns)
    exclude: tuple[int, ...] = ()

    def _reference(self, state: ControlState) -> tuple[np.ndarray, np.ndarray]:
        q_star, v_star = self.trajectory.sample(state.t)
        return q_star, v_star

    def compute_error(self, state: ControlState) -> np.ndarray:
        q_star, _ = self._reference(state)
        return pin.difference(state.model, q_star, state.q)[: state.nv]

    def compute_jacobian(self, state: ControlState) -> np.ndarray:
        q_star, _ = self._reference(state)
        return pin.dDifference(state.model, q_star, state.q, pin.ARG1)[: state.nv, : state.nv]

    def compute_feedforward(self, state: ControlState) -> np.ndarray:
        _, v_star = self._reference(state)
        return v_star[: state.nv].copy()

    def linear_equation(self, state: ControlState) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        # the trajectory is sampled once per step
        q_star, v_star = self._reference(state)
        e = pin.difference(state.model, q_star, state.q)[: state.nv]
        J = pin.dDifference(state.model, q_star, state.q, pin.ARG1)[: state.nv, : state.nv]
        return J, v_star[: state.nv] - self.gain(e) * e, e

    def is_converged(self, e: np.ndarray) -> bool:
        if self.tolerance is None:
            return True
        if self.exclude:
            e = np.delete(e, self.exclude)
        return bool(np.linalg.norm(e) <= self.tolerance)

    def describe(self) -> dict:
        return {"name": self.name, "type": "posture", "gain": self.gain.describe(), "weight": self.weight,
                "tolerance": self.tolerance, **({"not_for_completion": list(self.exclude)} if self.exclude else {}),
                "reference": self.trajectory.describe()}

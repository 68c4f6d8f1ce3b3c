"""A task: a differentiable error of the robot configuration and its reference.

Each task gives :math:`e(q, t)`, its Jacobian :math:`J = \\partial e / \\partial q_r`
(robot columns) and a feed-forward :math:`\\dot e^*`; the solver asks for

.. math:: J\\,\\dot q_r = \\dot e^* - \\lambda(e)\\,e

so that :math:`e` decays exponentially while the reference moves. The stack assigns
the priority level; a task knows nothing of the others.
"""

from __future__ import annotations

from abc import ABC, abstractmethod

import numpy as np

from manipulation.control.gains import Gain
from manipulation.control.state import ControlState


class Task(ABC):
    name: str
    gain: Gain
    weight: float

    @abstractmethod
    def compute_error(self, state: ControlState) -> np.ndarray:
        """:math:`e(q, t)`, shape (m,)."""

    @abstractmethod
    def compute_jacobian(self, state: ControlState) -> np.ndarray:
        """:math:`J = \\partial e / \\partial q_r`, shape (m, nv_robot): :math:`\\dot e = J \\dot q_r + \\partial e / \\partial t`."""

    def compute_feedforward(self, state: ControlState) -> np.ndarray:
        """:math:`-\\partial e / \\partial t`: the error rate the reference's motion asks for."""
        return np.zeros(self.dimension(state))

    def dimension(self, state: ControlState) -> int:
        return len(self.compute_error(state))

    def linear_equation(self, state: ControlState) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """``(J, v, e)`` with the desired task velocity :math:`v = \\dot e^* - \\lambda(e)\\,e`."""
        e = self.compute_error(state)
        return self.compute_jacobian(state), self.compute_feedforward(state) - self.gain(e) * e, e

    @abstractmethod
    def is_converged(self, e: np.ndarray) -> bool:
        """Whether the error ``e`` is within the task's tolerance."""

    @abstractmethod
    def describe(self) -> dict:
        """A JSON-ready description: name, type, frames, gain, tolerances, reference."""

"""Relative pose of two frames in SE(3): gripper/handle (grasp, release), object
surface/environment surface (put, lift), gripper/gripper (handover)."""

from __future__ import annotations

from dataclasses import dataclass
from functools import cached_property

import numpy as np
import pinocchio as pin

from manipulation.control.gains import Gain
from manipulation.control.state import ControlState
from manipulation.control.tasks.base import Task
from manipulation.control.trajectory import PoseReference

FULL_MASK = (True,) * 6


@dataclass(frozen=True)
class TaskFrame:
    r"""A frame of the composite model seen by a task.

    ``carrier``: a robot frame that holds this one rigidly (an object surface while the
    object is grasped). The object is a free-flyer whose pose is an input, so its own
    Jacobian in the robot joints is zero; held, it moves with the carrier c:

    .. math:: J_f = \mathrm{Ad}_{{}^oM_f^{-1}\,{}^oM_c}\, J_c
    """

    name: str
    frame_id: int
    carrier: int | None = None
    carrier_name: str | None = None

    def placement(self, state: ControlState) -> pin.SE3:
        return state.placement(self.frame_id)

    def jacobian(self, state: ControlState) -> np.ndarray:
        if self.carrier is None:
            return state.jacobian(self.frame_id)
        f_M_c = state.placement(self.frame_id).actInv(state.placement(self.carrier))
        return f_M_c.action @ state.jacobian(self.carrier)

    def describe(self) -> dict:
        return {"name": self.name} if self.carrier is None else {"name": self.name, "held_by": self.carrier_name}


@dataclass(frozen=True)
class RelativePoseTask(Task):
    r"""Pose of frame b in frame a, :math:`M(q) = {}^oM_a^{-1}\,{}^oM_b`, driven to the
    reference :math:`T^*(t)`.

    .. math::
        E = T^{*-1} M, \qquad e = S\,\log_6(E), \qquad
        J = S\,J_{\log}(E)\left(J_b - \mathrm{Ad}_{M^{-1}} J_a\right), \qquad
        \dot e^* = S\,J_{\log}(E)\,\mathrm{Ad}_{E^{-1}} V^*

    where :math:`J_a, J_b` are LOCAL frame Jacobians, :math:`V^* = T^{*-1}\dot T^*` the
    reference body twist and :math:`S` keeps the rows of ``mask`` (linear x y z, angular
    x y z in frame b). When frame b is measured (a vision estimate), the state holds the
    measured pose and the error uses it; the Jacobian is the model's.
    """

    name: str
    frame_a: TaskFrame
    frame_b: TaskFrame
    reference: PoseReference
    gain: Gain
    weight: float = 1.0
    mask: tuple[bool, ...] = FULL_MASK
    position_tolerance: float = 0.003
    orientation_tolerance: float = 0.03

    @cached_property
    def rows(self) -> np.ndarray:
        return np.flatnonzero(self.mask)

    def relative_pose(self, state: ControlState) -> pin.SE3:
        return self.frame_a.placement(state).actInv(self.frame_b.placement(state))

    def _residual(self, state: ControlState) -> tuple[pin.SE3, pin.SE3, np.ndarray]:
        M = self.relative_pose(state)
        target, twist = self.reference(state.t)
        return M, target.actInv(M), twist

    def compute_error(self, state: ControlState) -> np.ndarray:
        _, E, _ = self._residual(state)
        return pin.log6(E).vector[self.rows]

    def compute_jacobian(self, state: ControlState) -> np.ndarray:
        M, E, _ = self._residual(state)
        J_rel = self.frame_b.jacobian(state) - M.inverse().action @ self.frame_a.jacobian(state)
        return (pin.Jlog6(E) @ J_rel)[self.rows]

    def compute_feedforward(self, state: ControlState) -> np.ndarray:
        _, E, twist = self._residual(state)
        return (pin.Jlog6(E) @ (E.inverse().action @ twist))[self.rows]

    def linear_equation(self, state: ControlState) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        # one pass: the placements, the reference and Jlog6 are shared by e, J and the feed-forward
        M, E, twist = self._residual(state)
        Jlog = pin.Jlog6(E)
        rows = self.rows
        e = pin.log6(E).vector[rows]
        J_rel = self.frame_b.jacobian(state) - M.inverse().action @ self.frame_a.jacobian(state)
        ff = Jlog @ (E.inverse().action @ twist)
        return (Jlog @ J_rel)[rows], ff[rows] - self.gain(e) * e, e

    def is_converged(self, e: np.ndarray) -> bool:
        full = np.zeros(6)
        full[self.rows] = e
        return bool(np.linalg.norm(full[:3]) <= self.position_tolerance and np.linalg.norm(full[3:]) <= self.orientation_tolerance)

    def describe(self) -> dict:
        return {"name": self.name, "type": "relative_pose", "frame_a": self.frame_a.describe(),
                "frame_b": self.frame_b.describe(), "mask": list(self.mask), "gain": self.gain.describe(),
                "weight": self.weight, "tolerance": {"position": self.position_tolerance, "orientation": self.orientation_tolerance},
                "reference": self.reference.describe()}

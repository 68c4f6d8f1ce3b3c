"""A joint held at a value: ``q_j (-) value`` on the joint's Lie group."""

from __future__ import annotations

import numpy as np
import pinocchio as pin

from .function import DifferentiableFunction
from .kinematics import Kinematics, joint_configuration_slots, joint_id, joint_tangent_columns


class LockedJoint(DifferentiableFunction):
    r""":math:`f(q) = q_j \ominus v = \mathrm{pin.difference}(v, q_j)`, ``nv_j`` rows.

    Works for every joint type (a free-flyer gives the body-frame SE(3) log); the
    Jacobian is the ``ARG1`` block of ``pin.dDifference``, identity for vector joints.
    """

    def __init__(
        self, model: pin.Model, joint: int | str, value: np.ndarray, name: str | None = None
    ) -> None:
        self.joint = joint_id(model, joint)
        self.q_slots = joint_configuration_slots(model, self.joint)
        self.v_cols = joint_tangent_columns(model, self.joint)
        value = np.asarray(value, dtype=float).reshape(-1)
        if value.shape != self.q_slots.shape:
            raise ValueError(
                f"joint {model.names[self.joint]!r} has nq = {len(self.q_slots)}, "
                f"got a value of size {value.size}"
            )
        self.locked_value = value.copy()
        self._vector_joint = model.joints[self.joint].nq == model.joints[self.joint].nv and not (
            "Spherical" in model.joints[self.joint].shortname()
        )
        super().__init__(model, name or f"locked {model.names[self.joint]}", len(self.v_cols))

    def depends_on_joints(self) -> frozenset[int]:
        return frozenset((self.joint,))

    def evaluate(self, kin: Kinematics, jacobian: bool) -> tuple[np.ndarray, np.ndarray | None]:
        q = kin.q
        if self._vector_joint:
            value = q[self.q_slots] - self.locked_value
            if not jacobian:
                return value, None
            J = np.zeros((len(self.v_cols), self.model.nv))
            J[:, self.v_cols] = np.eye(len(self.v_cols))
            return value, J
        q_ref = q.copy()
        q_ref[self.q_slots] = self.locked_value
        value = pin.difference(self.model, q_ref, q)[self.v_cols]
        if not jacobian:
            return value, None
        D = pin.dDifference(self.model, q_ref, q, pin.ARG1)
        J = np.zeros((len(self.v_cols), self.model.nv))
        J[:, self.v_cols] = D[np.ix_(self.v_cols, self.v_cols)]
        return value, J

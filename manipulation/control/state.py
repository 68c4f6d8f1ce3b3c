"""What every task reads during one control step: the composite configuration with its
kinematics computed once, and the robot columns of the frame Jacobians."""

from __future__ import annotations

from dataclasses import dataclass, field

import numpy as np
import pinocchio as pin


def robot_velocity_count(scene) -> int:
    """Velocity variables of the robots: the composite model puts them before the objects."""
    return min((o.idx_v for o in scene.objects.values()), default=scene.nv)


@dataclass
class ControlState:
    r"""Kinematics of the composite model at ``q`` and time ``t``, computed once per step.

    The decision variable is :math:`\dot q_r`, the first ``nv`` velocity variables (the
    robots); objects are free-flyers whose poses are inputs (modelled or measured), so
    every Jacobian keeps only the robot columns.
    """

    model: pin.Model
    data: pin.Data
    q: np.ndarray  # composite configuration (objects at their modelled or measured poses)
    t: float
    nv: int  # robot velocity variables
    _jacobians: dict[int, np.ndarray] = field(default_factory=dict, repr=False)

    @classmethod
    def compute(cls, model: pin.Model, data: pin.Data, q: np.ndarray, t: float, nv: int) -> ControlState:
        pin.computeJointJacobians(model, data, q)
        pin.updateFramePlacements(model, data)
        return cls(model, data, q, t, nv)

    def placement(self, frame_id: int) -> pin.SE3:
        """World placement of a frame (a live reference into ``data``: read, do not keep)."""
        return self.data.oMf[frame_id]

    def jacobian(self, frame_id: int) -> np.ndarray:
        """(6, nv) LOCAL frame Jacobian restricted to the robot columns: the frame's body
        twist is ``J @ qdot_r``."""
        J = self._jacobians.get(frame_id)
        if J is None:
            J = pin.getFrameJacobian(self.model, self.data, frame_id, pin.LOCAL)[:, : self.nv]
            self._jacobians[frame_id] = J
        return J

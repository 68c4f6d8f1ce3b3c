"""System tasks: what the robot itself needs whatever it manipulates (balance of a legged
robot, position of a mobile base). They sit between the hard limits and the transition
task. The bundled robots are fixed-base, so :func:`system_tasks` returns none for them,
but the level exists in every stack."""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
import pinocchio as pin

from manipulation.control.gains import ConstantGain, Gain
from manipulation.control.state import ControlState
from manipulation.control.tasks.base import Task


class SystemTask(Task):
    """Marker base class: a task the robot needs for itself, above every manipulation task."""


@dataclass(frozen=True)
class CenterOfMassTask(SystemTask):
    r"""Balance: the horizontal position of the composite centre of mass over a support
    point :math:`p^*` (e.g. the centre of the feet's support polygon).

    .. math:: e = S\,(c(q) - p^*), \qquad J = S\,J_c(q)_{r}, \qquad S = [I_2\ 0]
    """

    name: str
    target: np.ndarray  # (2,) x y in the world
    gain: Gain = ConstantGain(2.0)
    weight: float = 1.0
    tolerance: float = 0.01

    def compute_error(self, state: ControlState) -> np.ndarray:
        c = pin.centerOfMass(state.model, state.data, state.q, False)
        return c[:2] - self.target

    def compute_jacobian(self, state: ControlState) -> np.ndarray:
        return pin.jacobianCenterOfMass(state.model, state.data, state.q, False)[:2, : state.nv]

    def is_converged(self, e: np.ndarray) -> bool:
        return bool(np.linalg.norm(e) <= self.tolerance)

    def describe(self) -> dict:
        return {"name": self.name, "type": "center_of_mass", "target_xy": [float(x) for x in self.target],
                "gain": self.gain.describe(), "weight": self.weight, "tolerance": self.tolerance}


@dataclass(frozen=True)
class BasePoseTask(SystemTask):
    r"""A mobile base: the world pose of the base frame held at :math:`M^*`.

    .. math:: e = \log_6(M^{*-1}\,{}^oM_b), \qquad J = J_{\log}(M^{*-1}\,{}^oM_b)\,J_b
    """

    name: str
    frame_id: int
    target: pin.SE3
    gain: Gain = ConstantGain(2.0)
    weight: float = 1.0
    tolerance: float = 0.01

    def compute_error(self, state: ControlState) -> np.ndarray:
        return pin.log6(self.target.actInv(state.placement(self.frame_id))).vector

    def compute_jacobian(self, state: ControlState) -> np.ndarray:
        E = self.target.actInv(state.placement(self.frame_id))
        return pin.Jlog6(E) @ state.jacobian(self.frame_id)

    def is_converged(self, e: np.ndarray) -> bool:
        return bool(np.linalg.norm(e) <= self.tolerance)

    def describe(self) -> dict:
        return {"name": self.name, "type": "base_pose", "frame_id": self.frame_id,
                "target_xyz_quat": pin.SE3ToXYZQUAT(self.target).tolist(), "gain": self.gain.describe(),
                "weight": self.weight, "tolerance": self.tolerance}


def system_tasks(model: pin.Model, nv: int) -> tuple[SystemTask, ...]:
    """The system tasks a composite robot needs: none for fixed-base arms. A robot whose
    root joint is a free-flyer would get its balance task here."""
    floating = [j for j in model.joints[1:] if j.idx_v < nv and j.shortname() == "JointModelFreeFlyer"]
    if not floating:
        return ()
    data = model.createData()
    c = pin.centerOfMass(model, data, pin.neutral(model), False)
    return (CenterOfMassTask("balance", np.asarray(c[:2])),)

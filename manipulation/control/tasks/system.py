"""System tasks: what the robot itself needs whatever it manipulates (balance of a legged
robot, position of a mobile base). They sit between the hard limits and the transition
task: a mobile base's planned pose here (:class:`PlanarBaseTask`), a standing robot's
feet and centre of mass in ``balance.py``; a fixed-base arm has none."""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
import pinocchio as pin

from manipulation.control.gains import ConstantGain, Gain
from manipulation.control.state import ControlState
from manipulation.control.tasks.base import Task
from manipulation.control.trajectory import JointTrajectory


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


@dataclass(frozen=True)
class PlanarBaseTask(SystemTask):
    r"""A mobile base follows its planned :math:`SE(2)` pose: the planar root joint's rows
    of :math:`e = q^*(t)^{-1} q` (pinocchio's ``difference``: the base's x, y and yaw error
    in its own frame), with the planned twist as feed-forward.

    .. math::
        e = \left[q^*(t) \ominus q\right]_{b}, \qquad
        J = \left[\frac{\partial (q^* \ominus q)}{\partial q}\right]_{b r}, \qquad
        \dot e^* = \dot q^*_b(t)

    :math:`J` is the inverse of :math:`SE(2)`'s right Jacobian on the base's three
    columns, zero elsewhere: the base is driven as planned, whatever the arms do, and
    the transition task below gets the arms only where the base already is right. The
    base's velocity limits are the hard bounds of its three columns (``JointLimits``).
    """

    name: str
    trajectory: JointTrajectory
    idx_v: int  # the root joint's first velocity variable
    gain: Gain = ConstantGain(2.0)
    weight: float = 1.0
    tolerance: float | None = 0.01  # norm of (x, y, yaw) error, m and rad

    def linear_equation(self, state: ControlState) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        q_star, v_star = self.trajectory.sample(state.t)
        rows = slice(self.idx_v, self.idx_v + 3)
        e = pin.difference(state.model, q_star, state.q)[rows]
        J = pin.dDifference(state.model, q_star, state.q, pin.ARG1)[rows, : state.nv]
        return J, v_star[rows] - self.gain(e) * e, e

    def compute_error(self, state: ControlState) -> np.ndarray:
        return self.linear_equation(state)[2]

    def compute_jacobian(self, state: ControlState) -> np.ndarray:
        return self.linear_equation(state)[0]

    def is_converged(self, e: np.ndarray) -> bool:
        return self.tolerance is None or bool(np.linalg.norm(e) <= self.tolerance)

    def describe(self) -> dict:
        return {"name": self.name, "type": "planar_base", "velocity_index": self.idx_v, "gain": self.gain.describe(),
                "weight": self.weight, "tolerance": self.tolerance, "reference": self.trajectory.describe()}


def planar_base_tasks(model: pin.Model, nv: int, trajectory: JointTrajectory, gain: Gain) -> tuple[SystemTask, ...]:
    """One :class:`PlanarBaseTask` per planar joint among the robot velocity variables (a
    mobile base's root), named ``base:<joint>``."""
    return tuple(PlanarBaseTask(f"base:{model.names[jid]}", trajectory, j.idx_v, gain)
                 for jid, j in enumerate(model.joints) if jid > 0 and j.idx_v < nv and j.shortname() == "JointModelPlanar")


def system_tasks(model: pin.Model, nv: int) -> tuple[SystemTask, ...]:
    """The system tasks a composite robot needs: none for fixed-base arms. A robot whose
    root joint is a free-flyer would get its balance task here."""
    floating = [j for j in model.joints[1:] if j.idx_v < nv and j.shortname() == "JointModelFreeFlyer"]
    if not floating:
        return ()
    data = model.createData()
    c = pin.centerOfMass(model, data, pin.neutral(model), False)
    return (CenterOfMassTask("balance", np.asarray(c[:2])),)

"""Gaze: a camera on actuated joints (a robot's head) keeps a point in view, on the joints
that carry the camera and nothing the transition task moves."""

from __future__ import annotations

from dataclasses import dataclass
from functools import cached_property

import numpy as np
import pinocchio as pin

from manipulation.control.gains import Gain
from manipulation.control.state import ControlState
from manipulation.control.tasks.base import Task

ON_AXIS = 1e-9  # below this distance from the optical axis the error is the limit of its formula


def _skew(r: np.ndarray) -> np.ndarray:
    return np.array([[0.0, -r[2], r[1]], [r[2], 0.0, -r[0]], [-r[1], r[0], 0.0]])


def gaze_error(r: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    r"""The error of a target at ``r`` in the camera's optical frame (z forward) and its
    derivative (2, 3) in ``r``: the rotation vector's x, y rows that turn the optical axis
    onto the target,

    .. math:: e = \frac{\theta}{s}\,r_{xy}, \qquad s = |r_{xy}|, \qquad \theta = \operatorname{atan2}(s, r_z)

    zero with the target on the axis, and growing up to pi behind the camera (the image
    coordinates :math:`r_{xy}/r_z` change sign there, and would push the target behind)."""
    s, n2 = float(np.hypot(r[0], r[1])), float(r @ r)
    theta = float(np.arctan2(s, r[2]))
    if s < ON_AXIS:  # theta / s -> 1 / r_z, and its derivative in s -> 0
        k = 1.0 / r[2] if r[2] > 0 else 0.0
        return k * r[:2], np.hstack([k * np.eye(2), -k * k * r[:2, None]])
    k = theta / s
    ds = np.array([r[0], r[1], 0.0]) / s
    dtheta = (r[2] * ds - s * np.array([0.0, 0.0, 1.0])) / n2
    dk = dtheta / s - theta * ds / s ** 2
    return k * r[:2], k * np.eye(2, 3) + np.outer(r[:2], dk)


@dataclass(frozen=True)
class GazeTask(Task):
    r"""The target point :math:`p` (a frame's origin: the marker being servoed, or the
    object of the transition) on the optical axis of the camera frame :math:`c`:
    :math:`r = R_c^T (p - o_c)` and :math:`e` of :func:`gaze_error`.

    .. math::
        \dot r = -v_c + [r]_\times \omega_c, \qquad
        J = \frac{\partial e}{\partial r}\,\left(-J_v + [r]_\times J_\omega\right) S_g

    with :math:`(J_v; J_\omega)` the camera's LOCAL Jacobian and :math:`S_g` the columns of
    ``columns`` (the joints that carry the camera and not the transition task's frames:
    a head's pan and tilt), zero elsewhere: the gaze moves the head only, and the motion
    of the target (an arm carrying it, the base turning) is a disturbance its gain takes
    out. The reference is constant (zero error), so there is no feed-forward."""

    name: str
    camera: int  # frame id of the optical frame
    target: int  # frame id of the point looked at
    columns: tuple[int, ...]  # velocity indices the task moves
    gain: Gain
    weight: float = 1.0
    camera_name: str = ""
    target_name: str = ""

    @cached_property
    def _columns(self) -> np.ndarray:
        return np.asarray(self.columns, dtype=int)

    def _target(self, state: ControlState) -> np.ndarray:
        return state.placement(self.camera).actInv(state.placement(self.target).translation)

    def linear_equation(self, state: ControlState) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        r = self._target(state)
        e, de = gaze_error(r)
        Jc = state.jacobian(self.camera)
        J = np.zeros((2, state.nv))
        J[:, self._columns] = de @ (-Jc[:3, self._columns] + _skew(r) @ Jc[3:, self._columns])
        return J, -self.gain(e) * e, e

    def compute_error(self, state: ControlState) -> np.ndarray:
        return gaze_error(self._target(state))[0]

    def compute_jacobian(self, state: ControlState) -> np.ndarray:
        return self.linear_equation(state)[0]

    def is_converged(self, e: np.ndarray) -> bool:
        return True  # the gaze never holds a segment back

    def describe(self) -> dict:
        return {"name": self.name, "type": "gaze", "camera": self.camera_name, "target": self.target_name,
                "velocity_columns": list(self.columns), "gain": self.gain.describe(), "weight": self.weight,
                "tolerance": None}


def carrying_columns(model: pin.Model, frame_id: int, nv: int) -> set[int]:
    """The robot velocity indices of the joints that move ``frame_id``."""
    joint = model.frames[frame_id].parentJoint
    columns = set()
    for jid in model.supports[joint]:
        if jid == 0:
            continue
        j = model.joints[jid]
        columns.update(k for k in range(j.idx_v, j.idx_v + j.nv) if k < nv)
    return columns


def gaze_columns(model: pin.Model, camera: int, busy: tuple[int, ...], nv: int) -> tuple[int, ...]:
    """The columns of the joints that carry ``camera`` but none of the frames ``busy``
    (those the transition task relates, and the robot's floating root: it moves with the
    whole body)."""
    columns = carrying_columns(model, camera, nv)
    for f in busy:
        columns -= carrying_columns(model, f, nv)
    roots = {k for jid, j in enumerate(model.joints) if jid > 0 and j.shortname() in ("JointModelFreeFlyer", "JointModelPlanar")
             for k in range(j.idx_v, j.idx_v + j.nv)}
    return tuple(sorted(columns - roots))

r"""Floating roots: a robot whose root link moves in the plane (``planar``: pinocchio's
:math:`SE(2)`, configuration ``x y cos sin``) or freely (``freeflyer``: :math:`SE(3)`,
``x y z qx qy qz qw``), as HPP's ``root_joint``.

The root joint is placed at the robot's ``base`` pose: a planar root moves in the x-y
plane of ``base``, and its bounds (``root_bounds``) are in that frame. Poses in
``init.roots`` / ``goal.roots`` are world poses of the root link; a planar root's pose
must lie in its plane (no height change, no roll or pitch relative to ``base``).
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np
import pinocchio as pin

from manipulation.errors import ProblemError
from manipulation.spec import models as m

PLANAR_TOLERANCE = 1e-6
"""How far (m or rad) a planar root's pose may leave its plane."""


@dataclass(frozen=True)
class RootFrame:
    """A floating root of the composite model: its joint and the bounds its samples take."""

    robot: str
    kind: str  # 'planar' | 'freeflyer'
    joint_id: int
    idx_q: int
    nq: int
    idx_v: int
    nv: int
    yaw: tuple[float, float] = (-math.pi, math.pi)  # planar: sampled yaw range

    @property
    def translation_slots(self) -> np.ndarray:
        return np.arange(self.idx_q, self.idx_q + (2 if self.kind == "planar" else 3))

    @property
    def rotation_slots(self) -> np.ndarray:
        """The unit-norm block: (cos, sin) of a planar root, the quaternion of a free-flyer."""
        first = self.idx_q + (2 if self.kind == "planar" else 3)
        return np.arange(first, self.idx_q + self.nq)


def root_joint_model(kind: str) -> pin.JointModel | None:
    """The pinocchio joint of a root kind (``None``: fixed)."""
    return {"fixed": None, "planar": pin.JointModelPlanar(), "freeflyer": pin.JointModelFreeFlyer()}[kind]


def bound_root(model: pin.Model, robot: m.Robot, workspace: m.Workspace) -> None:
    """Position bounds and velocity limits of the robot model's root joint (joint 1)."""
    b = robot.root_bounds or m.RootBounds()
    j = model.joints[1]
    axes = ("x", "y") if robot.root_joint == "planar" else ("x", "y", "z")
    for k, axis in enumerate(axes):
        lo, hi = getattr(b, axis) or (workspace.lower[k], workspace.upper[k])
        model.lowerPositionLimit[j.idx_q + k] = lo
        model.upperPositionLimit[j.idx_q + k] = hi
    rot = slice(j.idx_q + len(axes), j.idx_q + j.nq)
    model.lowerPositionLimit[rot] = -1.0001
    model.upperPositionLimit[rot] = 1.0001
    linear = (0, 1) if robot.root_joint == "planar" else (0, 1, 2)
    for k in range(j.nv):
        v = robot.root_velocity.linear if k in linear else robot.root_velocity.angular
        model.velocityLimit[j.idx_v + k] = v
        model.lowerVelocityLimit[j.idx_v + k] = -v


def check_root_keys(problem: m.Problem, where) -> None:
    """``root_bounds``, ``balance`` and ``init``/``goal.roots`` only where a root floats;
    ``init.roots`` for every floating one."""
    for name, robot in problem.robots.items():
        fixed = robot.root_joint == "fixed"
        if fixed and robot.root_bounds is not None:
            raise ProblemError(f"{where('robots', name, 'root_bounds')}: robot '{name}' has a fixed root "
                               "(root_joint: fixed): root_bounds bound a floating one. Remove root_bounds, or give "
                               "root_joint: planar or freeflyer.")
        b = robot.root_bounds
        if b is not None and ((robot.root_joint == "planar" and b.z is not None) or (robot.root_joint == "freeflyer" and b.yaw is not None)):
            axis = "z" if b.z is not None and robot.root_joint == "planar" else "yaw"
            raise ProblemError(f"{where('robots', name, 'root_bounds', axis)}: robot '{name}' has a {robot.root_joint} "
                               f"root, which root_bounds.{axis} does not apply to (planar: x, y, yaw; freeflyer: x, y, z).")
        for which, roots in (("init", problem.init.roots), ("goal", problem.goal.roots)):
            if fixed and name in roots:
                raise ProblemError(f"{where(which, 'roots', name)}: robot '{name}' has a fixed root (at its 'base'): "
                                   f"{which}.roots gives the pose of a floating one. Remove it, or set "
                                   f"robots.{name}.root_joint to planar or freeflyer.")
        if not fixed and name not in problem.init.roots:
            raise ProblemError(f"{where('init')}: robot '{name}' has a {robot.root_joint} root but init.roots gives no "
                               f"pose for it. Add 'roots: {{{name}: {{xyz: [x, y, z], rpy: [0, 0, yaw]}}}}' under init.")
    for which, roots in (("init", problem.init.roots), ("goal", problem.goal.roots)):
        for name in roots:
            if name not in problem.robots:
                raise ProblemError(f"{where(which, 'roots', name)}: {which}.roots names robot '{name}', which the "
                                   f"problem does not declare (robots: {', '.join(problem.robots)}).")


def root_configuration(root: RootFrame, base: pin.SE3, pose: pin.SE3, where: str) -> np.ndarray:
    """The root joint's configuration that puts the root link at world ``pose``."""
    local = base.inverse() * pose
    if root.kind == "freeflyer":
        return pin.SE3ToXYZQUAT(local)
    R = local.rotation
    off = max(abs(local.translation[2]), abs(R[2, 0]), abs(R[2, 1]))
    if off > PLANAR_TOLERANCE:
        raise ProblemError(f"{where}: robot '{root.robot}' has a planar root, which moves in the x-y plane of its "
                           f"'base'; this pose leaves that plane by {off:.3g} (height or tilt). Give the base's height "
                           "and a rotation about its z axis only.")
    yaw = math.atan2(R[1, 0], R[0, 0])
    return np.array([local.translation[0], local.translation[1], math.cos(yaw), math.sin(yaw)])


def check_root_in_bounds(model: pin.Model, root: RootFrame, q: np.ndarray, where: str, which: str) -> None:
    slots = root.translation_slots
    lo, hi = model.lowerPositionLimit[slots], model.upperPositionLimit[slots]
    x = q[slots]
    if np.any(x < lo - 1e-9) or np.any(x > hi + 1e-9):
        raise ProblemError(f"{where}: {which} position of robot '{root.robot}''s root {np.round(x, 4).tolist()} (in its "
                           f"base frame) is outside its bounds {lo.tolist()} .. {hi.tolist()}. Move it, or widen "
                           f"robots.{root.robot}.root_bounds.")


def sample_roots(q: np.ndarray, roots, model: pin.Model, rng: np.random.Generator) -> None:
    """Draw the given floating roots in place: positions uniform in their bounds, a planar
    yaw uniform in its range, a free-flyer's rotation uniform on SO(3) (a normalised
    Gaussian quaternion)."""
    for r in roots:
        t = r.translation_slots
        lo, hi = model.lowerPositionLimit[t], model.upperPositionLimit[t]
        q[t] = lo + rng.random(len(t)) * (hi - lo)
        if r.kind == "planar":
            yaw = r.yaw[0] + rng.random() * (r.yaw[1] - r.yaw[0])
            q[r.rotation_slots] = (math.cos(yaw), math.sin(yaw))
        else:
            quat = rng.standard_normal(4)
            q[r.rotation_slots] = quat / np.linalg.norm(quat)

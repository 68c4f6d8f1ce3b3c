"""A composite model built as the notes show: ur3_gripper (example-robot-data) + one
free-flying 4 cm box, with gripper, handle, box-bottom and table frames/polygons."""

from __future__ import annotations

import importlib.metadata as md
from dataclasses import dataclass
from pathlib import Path

import numpy as np
import pinocchio as pin
import pytest

from manipulation.constraints import ConvexPolygon

SHARE = Path(md.distribution("example-robot-data").locate_file("cmeel.prefix/share")).resolve()
UR3 = SHARE / "example-robot-data/robots/ur_description/urdf/ur3_gripper.urdf"
HALF = 0.02  # box half size


@dataclass(frozen=True)
class BoxScene:
    model: pin.Model
    gripper: int  # frame ids
    handle: int
    box_joint: int
    box_bottom: ConvexPolygon
    table: ConvexPolygon
    shelf: ConvexPolygon
    clearance: float

    def random_q(self, rng: np.random.Generator) -> np.ndarray:
        q = np.empty(self.model.nq)
        q[:6] = rng.uniform(-np.pi, np.pi, 6)
        for i in range(6, self.model.nq, 7):
            q[i : i + 3] = rng.uniform([-0.4, -0.4, 0.0], [0.4, 0.4, 0.4])
            quat = rng.normal(size=4)
            q[i + 3 : i + 7] = quat / np.linalg.norm(quat)
        return q


def _xyzquat(x, y, z, qx, qy, qz, qw) -> pin.SE3:
    return pin.XYZQUATToSE3(np.array([x, y, z, qx, qy, qz, qw], dtype=float))


def _box(name: str) -> pin.Model:
    obj = pin.Model()
    j = obj.addJoint(0, pin.JointModelFreeFlyer(), pin.SE3.Identity(), f"{name}/root_joint")
    obj.appendBodyToJoint(j, pin.Inertia.FromBox(0.1, 0.04, 0.04, 0.04), pin.SE3.Identity())
    body = obj.addBodyFrame(f"{name}/base_link", j, pin.SE3.Identity(), obj.addJointFrame(j, 0))
    # handle x axis (approach) pointing down -z_box: the gripper comes from above
    Ry = pin.utils.rotate("y", np.pi / 2)
    obj.addFrame(pin.Frame(f"{name}/handle", j, body, pin.SE3(Ry, np.zeros(3)), pin.FrameType.OP_FRAME))
    obj.lowerPositionLimit[:3] = -1.0
    obj.upperPositionLimit[:3] = 1.0
    return obj


def box_polygon(name: str, z: float, normal_z: float) -> ConvexPolygon:
    """A box face: the bottom (z = -HALF, facing down) or the top (z = +HALF, facing up)."""
    sq = np.array([[1, 1], [-1, 1], [-1, -1], [1, -1]], dtype=float) * HALF
    return ConvexPolygon(f"{name}/base_link", np.column_stack((sq, np.full(4, z))), (0, 0, normal_z),
                         f"{name}/{'top' if normal_z > 0 else 'bottom'}")


def build_two_boxes() -> pin.Model:
    """The UR3 with two boxes (``box`` and ``box2``), for stacking."""
    base = build_box_scene().model
    return pin.appendModel(base, _box("box2"), 0, pin.SE3.Identity())


def build_box_scene() -> BoxScene:
    robot = pin.buildModelFromUrdf(str(UR3))
    tool0 = robot.getFrameId("tool0")
    f = robot.frames[tool0]
    robot.addFrame(
        pin.Frame(
            "ur3/gripper",
            f.parentJoint,
            tool0,
            # HPP's SRDF <position> text is x y z qw qx qy qz (hpp-manipulation-urdf
            # PositionFactory): the gripper x (approach) axis is tool0's z, out of the flange
            f.placement * _xyzquat(0, 0, 0.055, -0.5, -0.5, -0.5, 0.5),
            pin.FrameType.OP_FRAME,
        )
    )
    # a fixed frame for the table surface, off the world origin, to exercise env frames
    robot.addFrame(
        pin.Frame("table/top", 0, 0, pin.SE3(np.eye(3), np.array([0.0, 0.0, -0.1])),
                  pin.FrameType.OP_FRAME)
    )
    model = pin.appendModel(robot, _box("box"), 0, pin.SE3.Identity())
    bottom = box_polygon("box", -HALF, -1.0)
    table = ConvexPolygon(
        "table/top",
        np.array([[0.1, -0.3, 0.1], [0.45, -0.3, 0.1], [0.45, 0.3, 0.1], [0.1, 0.3, 0.1]]),
        (0, 0, 1),
        "table/top",
    )
    shelf = ConvexPolygon(
        None,
        np.array([[-0.4, -0.1, 0.2], [-0.2, -0.1, 0.2], [-0.2, 0.1, 0.2], [-0.4, 0.1, 0.2]]),
        None,
        "shelf",
    )
    return BoxScene(
        model,
        model.getFrameId("ur3/gripper"),
        model.getFrameId("box/handle"),
        model.getJointId("box/root_joint"),
        bottom,
        table,
        shelf,
        0.03,
    )


@pytest.fixture(scope="session")
def scene() -> BoxScene:
    return build_box_scene()


@pytest.fixture
def rng() -> np.random.Generator:
    return np.random.default_rng(12345)


def finite_difference_jacobian(model, f, q, h=1e-6):
    """Central differences on the Lie group: column i from q (+) (+-h e_i)."""
    cols = []
    for i in range(model.nv):
        v = np.zeros(model.nv)
        v[i] = h
        cols.append((f(pin.integrate(model, q, v)) - f(pin.integrate(model, q, -v))) / (2 * h))
    return np.column_stack(cols)

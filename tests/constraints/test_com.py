"""The centre of mass of a robot in a foot frame (relative-com, support polygon): values
against pinocchio's own CoM, Jacobians against central finite differences on the Lie
group (a free-flyer root), on Talos with a free-flyer box appended (left out of the CoM)."""

from __future__ import annotations

import importlib.metadata as md
from pathlib import Path

import numpy as np
import pinocchio as pin
import pytest

from manipulation.constraints import Kinematics
from manipulation.constraints.com import ComInFoot, ComInPolygon, subtree_com

SHARE = Path(md.distribution("example-robot-data").locate_file("cmeel.prefix/share")).resolve()
TALOS = SHARE / "example-robot-data/robots/talos_data/robots/talos_reduced.urdf"


@pytest.fixture(scope="module")
def talos_and_box() -> pin.Model:
    robot = pin.buildModelFromUrdf(str(TALOS), pin.JointModelFreeFlyer())
    box = pin.Model()
    j = box.addJoint(0, pin.JointModelFreeFlyer(), pin.SE3.Identity(), "box")
    box.appendBodyToJoint(j, pin.Inertia.FromBox(2.0, 0.1, 0.1, 0.1), pin.SE3.Identity())
    model = pin.appendModel(robot, box, 0, pin.SE3.Identity())
    jb = model.joints[model.getJointId("box")]
    for first in (0, jb.idx_q):  # the free-flyers' translations: finite bounds for the draws
        model.lowerPositionLimit[first:first + 3] = -1.0
        model.upperPositionLimit[first:first + 3] = 1.0
    return model


def _random(model: pin.Model, rng: np.random.Generator) -> np.ndarray:
    lo = np.maximum(model.lowerPositionLimit, -3.0)
    hi = np.minimum(model.upperPositionLimit, 3.0)
    q = lo + rng.random(model.nq) * (hi - lo)
    return pin.normalize(model, q)


def _numerical_jacobian(f, model: pin.Model, q: np.ndarray, eps: float = 1e-6) -> np.ndarray:
    cols = [(f.value(pin.integrate(model, q, eps * e)) - f.value(pin.integrate(model, q, -eps * e))) / (2 * eps)
            for e in np.eye(model.nv)]
    return np.array(cols).T


def test_subtree_com_leaves_out_the_box(talos_and_box: pin.Model) -> None:
    model = talos_and_box
    robot = pin.buildModelFromUrdf(str(TALOS), pin.JointModelFreeFlyer())
    rng = np.random.default_rng(1)
    q = _random(model, rng)
    expected = pin.centerOfMass(robot, robot.createData(), q[:robot.nq])
    np.testing.assert_allclose(subtree_com(model, model.createData(), q, 1), expected, atol=1e-12)


@pytest.mark.parametrize("seed", [0, 1, 2])
def test_com_in_foot_jacobian_matches_finite_differences(talos_and_box: pin.Model, seed: int) -> None:
    model = talos_and_box
    q = _random(model, np.random.default_rng(seed))
    f = ComInFoot(model, 1, "left_sole_link", reference=np.array([0.1, -0.2, 0.3]))
    J = f.jacobian(q)
    assert J.shape == (3, model.nv)
    np.testing.assert_allclose(J, _numerical_jacobian(f, model, q), atol=1e-6)
    box = model.joints[model.getJointId("box")]
    assert np.all(J[:, box.idx_v:box.idx_v + 6] == 0.0)  # the box is not part of the robot


def test_com_in_foot_value_is_the_com_in_the_foot_frame(talos_and_box: pin.Model) -> None:
    model = talos_and_box
    q = _random(model, np.random.default_rng(3))
    data = model.createData()
    pin.framesForwardKinematics(model, data, q)
    foot = data.oMf[model.getFrameId("left_sole_link")]
    c = subtree_com(model, model.createData(), q, 1)
    f = ComInFoot(model, 1, "left_sole_link")
    np.testing.assert_allclose(f.value(q), foot.actInv(c), atol=1e-12)
    kin = Kinematics(model)
    kin.update(q, jacobians=True)
    value, _ = f.evaluate(kin, True)  # the Jacobian pass leaves the value as it was
    np.testing.assert_allclose(value, foot.actInv(c), atol=1e-12)


def test_com_in_polygon_rows_and_jacobian(talos_and_box: pin.Model) -> None:
    model = talos_and_box
    q = _random(model, np.random.default_rng(4))
    normals = np.array([[1.0, 0.0], [0.0, 1.0], [-1.0, 0.0], [0.0, -1.0]])
    offsets = np.array([0.1, 0.05, 0.1, 0.05])
    f = ComInPolygon(model, 1, "left_sole_link", normals, offsets)
    r = ComInFoot(model, 1, "left_sole_link").value(q)
    np.testing.assert_allclose(f.value(q), normals @ r[:2] - offsets, atol=1e-12)
    np.testing.assert_allclose(f.jacobian(q), _numerical_jacobian(f, model, q), atol=1e-6)

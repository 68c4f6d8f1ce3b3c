"""Every Jacobian against central finite differences on the Lie group."""

from __future__ import annotations

import numpy as np
import pinocchio as pin
import pytest

from manipulation.constraints import (
    LockedJoint,
    Placement,
    PlacementComplement,
    RelativeTransformation,
    Transformation,
    grasp,
    pregrasp,
    preplacement,
    tilt,
)

from manipulation.constraints.contact import ContactCentreOffset

from .conftest import finite_difference_jacobian


def check_jacobian(scene, f, q, tol=2e-5):
    J = f.jacobian(q)
    assert J.shape == (f.output_size, scene.model.nv)
    Jfd = finite_difference_jacobian(scene.model, f.value, q)
    np.testing.assert_allclose(J, Jfd, atol=tol * max(1.0, np.abs(Jfd).max()))


def random_se3(rng: np.random.Generator) -> pin.SE3:
    """A uniform rotation and a translation in [-1, 1]^3 (as ``pin.SE3.Random``), drawn
    from the test's seeded generator rather than pinocchio's global one, whose state
    depends on which tests ran before."""
    x, y, z, w = rng.normal(size=4)
    return pin.SE3(pin.Quaternion(w, x, y, z).normalized().matrix(), rng.uniform(-1.0, 1.0, 3))


def test_relative_transformation_jacobian(scene, rng):
    M_a = random_se3(rng)
    M_b = random_se3(rng)
    for mask in [(True,) * 6, (True, True, True, False, True, True), (False, True, False, True, False, True)]:
        f = RelativeTransformation(scene.model, scene.gripper, scene.handle, M_a, M_b, mask)
        for _ in range(5):
            check_jacobian(scene, f, scene.random_q(rng))


def test_relative_transformation_value_is_pose_of_b_in_a(scene, rng):
    q = scene.random_q(rng)
    f = RelativeTransformation(scene.model, scene.gripper, scene.handle)
    data = scene.model.createData()
    pin.framesForwardKinematics(scene.model, data, q)
    M = data.oMf[scene.gripper].actInv(data.oMf[scene.handle])
    np.testing.assert_allclose(f.value(q), np.r_[M.translation, pin.log3(M.rotation)], atol=1e-12)


def test_transformation_jacobian(scene, rng):
    ref = random_se3(rng)
    f = Transformation(scene.model, scene.gripper, random_se3(rng), ref)
    g = Transformation(scene.model, "box/base_link", None, ref, (True, True, False, False, False, True))
    for _ in range(5):
        q = scene.random_q(rng)
        check_jacobian(scene, f, q)
        check_jacobian(scene, g, q)


def test_pregrasp_backs_gripper_off_along_handle_x(scene, rng):
    """At f = 0 the gripper frame sits at -clearance along the handle's x axis."""
    f = pregrasp(scene.model, scene.gripper, scene.handle, scene.clearance)
    check_jacobian(scene, f, scene.random_q(rng))
    q = scene.random_q(rng)
    data = scene.model.createData()
    pin.framesForwardKinematics(scene.model, data, q)
    oMg = data.oMf[scene.gripper]
    # move the box so that the pregrasp holds exactly, then read the offset
    oMh = oMg * pin.SE3(np.eye(3), np.array([scene.clearance, 0.0, 0.0]))
    oMbox = oMh * scene.model.frames[scene.handle].placement.inverse()
    q[6:13] = pin.SE3ToXYZQUAT(oMbox)
    assert np.linalg.norm(f.value(q)) < 1e-12
    pin.framesForwardKinematics(scene.model, data, q)
    g_in_h = data.oMf[scene.handle].actInv(data.oMf[scene.gripper])
    np.testing.assert_allclose(g_in_h.translation, [-scene.clearance, 0, 0], atol=1e-12)
    assert np.linalg.norm(grasp(scene.model, scene.gripper, scene.handle).value(q)) > 0.9 * scene.clearance


def _q_box_at(scene, rng, xyz, quat=None):
    q = scene.random_q(rng)
    q[6:9] = xyz
    if quat is not None:
        q[9:13] = quat
    return q


@pytest.mark.parametrize(
    "xyz",
    [(0.3, 0.1, 0.05), (0.6, 0.4, 0.05), (0.3, 0.5, 0.02), (0.0, 0.0, 0.3), (-0.5, 0.0, 0.25)],
)
def test_placement_jacobian_inside_and_outside(scene, rng, xyz):
    f = Placement(scene.model, [scene.box_bottom], [scene.table, scene.shelf])
    c = PlacementComplement(f)
    pre = preplacement(scene.model, [scene.box_bottom], [scene.table, scene.shelf], 0.05)
    for _ in range(3):
        q = _q_box_at(scene, rng, xyz)
        for fn in (f, c, pre):
            check_jacobian(scene, fn, q)


@pytest.mark.parametrize("supports", ["table", "table+shelf"])
@pytest.mark.parametrize("xyz", [(0.3, 0.1, 0.05), (0.6, 0.4, 0.05), (-0.5, 0.0, 0.25)])
def test_contact_centre_offset_is_placement_rows_1_2(scene, rng, xyz, supports):
    """Over the polygon (table: x, y in [-0.5, 0.5]) and off it; one pair takes the fast path."""
    env = [scene.table] if supports == "table" else [scene.table, scene.shelf]
    f = Placement(scene.model, [scene.box_bottom], env)
    inside = ContactCentreOffset(f)
    for _ in range(3):
        q = _q_box_at(scene, rng, xyz)
        np.testing.assert_allclose(inside.value(q), f.value(q)[1:3], atol=1e-12)
        check_jacobian(scene, inside, q)


def test_placement_zero_exactly_when_resting_with_margin(scene, rng):
    f = Placement(scene.model, [scene.box_bottom], [scene.table], margin=1e-4)
    yaw = 0.7
    quat = [0, 0, np.sin(yaw / 2), np.cos(yaw / 2)]
    q = _q_box_at(scene, rng, (0.3, 0.1, HALF_PLUS(1e-4)), quat)
    np.testing.assert_allclose(f.value(q), 0.0, atol=1e-12)
    # the complement's yaw is relative to the contact frames: it moves with the box's yaw
    c = PlacementComplement(f)
    q2 = q.copy()
    q2[9:13] = [0, 0, np.sin((yaw + 0.2) / 2), np.cos((yaw + 0.2) / 2)]
    np.testing.assert_allclose(np.angle(np.exp(1j * (c.value(q2)[2] - c.value(q)[2]))), 0.2, atol=1e-12)
    # upside down, touching, outside, tilted: all violate it
    for xyz, quat in [
        ((0.3, 0.1, HALF_PLUS(1e-4)), [1, 0, 0, 0]),
        ((0.3, 0.1, HALF_PLUS(1e-3)), None),
        ((0.5, 0.1, HALF_PLUS(1e-4)), [0, 0, 0, 1]),
        ((0.3, 0.1, HALF_PLUS(1e-4)), [np.sin(0.05), 0, 0, np.cos(0.05)]),
    ]:
        q = _q_box_at(scene, rng, xyz, [0, 0, 0, 1] if quat is None else quat)
        assert np.linalg.norm(f.value(q)) > 5e-4


def HALF_PLUS(margin):
    # table top is 0.1 above the "table/top" frame at z = -0.1: world z = 0
    return 0.02 + margin


def test_tilt_is_zero_iff_normals_align():
    for angle in [0.0, 0.3, 2.0]:
        e, _ = tilt(pin.utils.rotate("z", angle))
        np.testing.assert_allclose(e, 0.0, atol=1e-15)
    e, _ = tilt(pin.utils.rotate("z", 1.0) @ pin.utils.rotate("x", 0.2))
    assert abs(np.linalg.norm(e) - 0.2) < 1e-12
    e, _ = tilt(pin.utils.rotate("x", 3.0))
    assert abs(np.linalg.norm(e) - 3.0) < 1e-12


def test_locked_joint_jacobian_revolute_and_free_flyer(scene, rng):
    q_ref = scene.random_q(rng)
    for joint, slots in [("elbow_joint", slice(2, 3)), ("box/root_joint", slice(6, 13))]:
        f = LockedJoint(scene.model, joint, q_ref[slots])
        np.testing.assert_allclose(f.value(q_ref), 0.0, atol=1e-12)
        for _ in range(3):
            check_jacobian(scene, f, scene.random_q(rng))

"""Explicit constraints that read each other's output: box2 placed on box (an object
polygon as the support), box grasped by the gripper. Substitution in dependency order and
the chain rule through both."""

from __future__ import annotations

import numpy as np
import pinocchio as pin
import pytest

from manipulation.constraints import (
    ConstraintSet,
    ExplicitPlacement,
    Implicit,
    Placement,
    Transformation,
    explicit_grasp,
)

from .conftest import HALF, box_polygon, build_two_boxes, finite_difference_jacobian


@pytest.fixture(scope="module")
def two_boxes():
    return build_two_boxes()


def random_q(model, rng):
    q = np.empty(model.nq)
    q[:6] = rng.uniform(-np.pi, np.pi, 6)
    for i in (6, 13):
        q[i : i + 3] = rng.uniform(-0.4, 0.4, 3)
        quat = rng.normal(size=4)
        q[i + 3 : i + 7] = quat / np.linalg.norm(quat)
    return q


def stacked_set(model, implicit=()):
    on_box = ExplicitPlacement(model, [box_polygon("box2", -HALF, -1.0)], [box_polygon("box", HALF, 1.0)],
                               name="box2 on box")
    held = explicit_grasp(model, "ur3/gripper", "box/handle", name="gripper holds box")
    # given in the wrong order on purpose: the set sorts them by dependency
    return ConstraintSet(model, list(implicit), [on_box, held]), on_box, held


def test_substitution_follows_dependencies(two_boxes, rng):
    model = two_boxes
    cs, on_box, held = stacked_set(model)
    assert cs.explicit == (held, on_box)
    q0 = random_q(model, rng)
    cs.set_rhs_from(q0)
    res = cs.project(random_q(model, rng))
    assert res.success and res.iterations == 0
    data = model.createData()
    pin.framesForwardKinematics(model, data, res.q)
    top = data.oMf[model.getFrameId("box/base_link")].act(np.array([0, 0, HALF]))
    bottom2 = data.oMf[model.getFrameId("box2/base_link")].act(np.array([0, 0, -HALF]))
    up, up2 = data.oMf[model.getFrameId("box/base_link")].rotation[:, 2], data.oMf[model.getFrameId("box2/base_link")].rotation[:, 2]
    assert np.dot(bottom2 - top, up) == pytest.approx(1e-4, abs=1e-12)
    assert np.dot(up, up2) == pytest.approx(1.0, abs=1e-12)
    check = Placement(model, [box_polygon("box2", -HALF, -1.0)], [box_polygon("box", HALF, 1.0)])
    assert np.linalg.norm(check.value(res.q)) < 1e-10


def test_chain_rule_through_two_explicit_levels(two_boxes, rng):
    model = two_boxes
    target = pin.SE3(np.eye(3), np.array([0.3, 0.1, 0.3]))
    f = Transformation(model, "box2/base_link", None, target, (True, True, True, False, False, False), "box2 at")
    cs, _, _ = stacked_set(model, [Implicit.equal_to_zero(f)])
    cs.set_rhs_from(random_q(model, rng))
    free = cs.free_columns
    assert list(free) == list(range(6))  # only the arm is solved by Newton
    for _ in range(3):
        q = cs.apply_explicit(random_q(model, rng))
        (e, J), = cs.levels(q, jacobian=True)
        Jfd = finite_difference_jacobian(model, lambda qq: cs.levels(cs.apply_explicit(qq), False)[0][0], q)
        np.testing.assert_allclose(J, Jfd[:, free], atol=1e-5)
    res = cs.project(random_q(model, rng))
    assert res.success
    assert np.linalg.norm(f.value(res.q)) < 1e-4

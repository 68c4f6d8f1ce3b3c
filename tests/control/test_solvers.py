"""The hierarchy holds, the two solvers agree where they should, and a level that cannot
be met does not stall the loop."""

from __future__ import annotations

import time

import numpy as np
import pinocchio as pin
import pytest

from manipulation.control import ConstantGain, PoseInterpolation, PseudoInverseSolver, QPCascade, RelativePoseTask, TaskFrame
from manipulation.control.solvers import LevelEquation, damped_pinv

from .conftest import state_at

N = 7


def random_levels(rng, rows=(3, 3, 7)) -> list[LevelEquation]:
    return [LevelEquation(f"L{k}", rng.normal(size=(m, N)), rng.normal(size=m)) for k, m in enumerate(rows)]


def test_damped_pinv_is_the_pseudo_inverse_without_damping():
    rng = np.random.default_rng(0)
    A = rng.normal(size=(3, N))
    pinv, null = damped_pinv(A, 0.0)
    np.testing.assert_allclose(pinv, np.linalg.pinv(A), atol=1e-10)
    np.testing.assert_allclose(A @ null, 0.0, atol=1e-10)
    np.testing.assert_allclose(null @ null, null, atol=1e-10)


@pytest.mark.parametrize("seed", range(4))
def test_a_lower_level_cannot_degrade_an_upper_one(seed):
    rng = np.random.default_rng(seed)
    levels = random_levels(rng)  # 3 + 3 + 7 rows on 7 variables: levels 2 and 3 conflict
    lower, upper = -0.8 * np.ones(N), 0.8 * np.ones(N)  # tight enough to be active
    solver = QPCascade()
    alone = solver.solve(levels[:1], lower, upper).residuals[0]
    two = solver.solve(levels[:2], lower, upper).residuals
    three = solver.solve(levels, lower, upper)
    assert alone == pytest.approx(two[0], abs=1e-6)
    assert alone == pytest.approx(three.residuals[0], abs=1e-6)
    assert two[1] == pytest.approx(three.residuals[1], abs=1e-6)
    assert three.residuals[2] > 1e-2  # the conflict is real: the lowest level is not met
    assert np.all(three.qdot >= lower - 1e-9) and np.all(three.qdot <= upper + 1e-9)


def test_lower_level_uses_what_the_upper_one_leaves(ur3):
    """Grasp position (3 rows) over a 6-joint arm: the posture level still acts in the
    3-dimensional null space, without touching the position rows."""
    rng = np.random.default_rng(1)
    J1, v1 = rng.normal(size=(3, 6)), rng.normal(size=3)
    J2, v2 = np.eye(6), rng.normal(size=6)
    levels = [LevelEquation("position", J1, v1), LevelEquation("posture", J2, v2)]
    big = 1e3 * np.ones(6)
    x_top = QPCascade(regularization=1e-9).solve(levels[:1], -big, big).qdot
    x = QPCascade(regularization=1e-9).solve(levels, -big, big).qdot
    np.testing.assert_allclose(J1 @ x, v1, atol=1e-6)
    assert np.linalg.norm(x - v2) < np.linalg.norm(x_top - v2) - 0.1


@pytest.mark.parametrize("seed", range(3))
def test_cascade_and_pseudo_inverse_agree_on_compatible_tasks(seed):
    rng = np.random.default_rng(seed)
    x0 = rng.uniform(-0.5, 0.5, N)
    levels = [LevelEquation(lv.name, lv.J, lv.J @ x0) for lv in random_levels(rng, rows=(3, 2, 7))]
    lower, upper = -np.ones(N), np.ones(N)
    qp = QPCascade(regularization=1e-9).solve(levels, lower, upper)
    pinv = PseudoInverseSolver(damping=1e-6).solve(levels, lower, upper)
    np.testing.assert_allclose(qp.qdot, x0, atol=1e-5)
    np.testing.assert_allclose(pinv.qdot, x0, atol=1e-5)
    assert qp.solved


def test_cascade_and_pseudo_inverse_agree_without_active_bounds(seed=5):
    """Conflicting levels, bounds far away: both compute the lexicographic optimum."""
    rng = np.random.default_rng(seed)
    levels = random_levels(rng, rows=(3, 3, 7))
    big = 1e3 * np.ones(N)
    qp = QPCascade(regularization=1e-9).solve(levels, -big, big)
    pinv = PseudoInverseSolver(damping=1e-9).solve(levels, -big, big)
    np.testing.assert_allclose(qp.qdot, pinv.qdot, atol=1e-4)


def test_on_a_real_grasp_task_the_two_solvers_agree(panda):
    g, h = panda.grippers["panda/hand"], panda.handles["box/top"]
    s = state_at(panda, panda.q_init, 0.5)
    M = s.placement(g.frame_id).actInv(s.placement(h.frame_id))
    ref = PoseInterpolation(M, M * pin.exp6(np.array([0.02, 0.0, -0.03, 0.0, 0.1, 0.0])), 0.0, 1.0)
    task = RelativePoseTask("grasp", TaskFrame(g.name, g.frame_id), TaskFrame(h.name, h.frame_id), ref, ConstantGain(2.0))
    J, v, _ = task.linear_equation(s)
    levels = [LevelEquation("grasp", J, v), LevelEquation("posture", np.eye(7), np.zeros(7))]
    big = 10 * np.ones(7)
    qp = QPCascade(regularization=1e-8).solve(levels, -big, big)
    pinv = PseudoInverseSolver(damping=1e-4).solve(levels, -big, big)
    np.testing.assert_allclose(J @ qp.qdot, v, atol=1e-6)
    np.testing.assert_allclose(qp.qdot, pinv.qdot, atol=1e-5)
    # the default damping of both (mu^2 = 1e-4) keeps them together
    qp = QPCascade().solve(levels, -big, big)
    pinv = PseudoInverseSolver().solve(levels, -big, big)
    np.testing.assert_allclose(J @ qp.qdot, v, atol=1e-3)
    np.testing.assert_allclose(qp.qdot, pinv.qdot, atol=1e-5)


def test_pseudo_inverse_clips_to_the_bounds():
    rng = np.random.default_rng(2)
    levels = random_levels(rng, rows=(7,))
    levels = [LevelEquation("big", levels[0].J, 100 * levels[0].v)]
    x = PseudoInverseSolver().solve(levels, -0.1 * np.ones(N), 0.1 * np.ones(N)).qdot
    assert np.all(np.abs(x) <= 0.1 + 1e-12)


def test_an_unreachable_lower_level_returns_within_the_iteration_cap():
    rng = np.random.default_rng(3)
    J1 = rng.normal(size=(6, N))
    v1 = rng.normal(size=6)
    levels = [
        LevelEquation("top", J1, v1),
        LevelEquation("contradiction", J1, -1e3 * v1),  # asks the opposite of the level above, far outside the bounds
        LevelEquation("posture", np.eye(N), 1e3 * np.ones(N)),
    ]
    lower, upper = -0.5 * np.ones(N), 0.5 * np.ones(N)
    solver = QPCascade(max_iter=30, max_iter_in=10)
    top_alone = solver.solve(levels[:1], lower, upper).residuals[0]
    start = time.perf_counter()
    for _ in range(20):
        result = solver.solve(levels, lower, upper)
    elapsed = (time.perf_counter() - start) / 20
    assert all(it <= 30 for it in result.iterations)
    assert elapsed < 0.02
    assert result.residuals[0] == pytest.approx(top_alone, abs=1e-5)
    assert np.all(result.qdot >= lower - 1e-12) and np.all(result.qdot <= upper + 1e-12)


def test_zero_width_bounds_are_respected():
    rng = np.random.default_rng(4)
    levels = random_levels(rng)
    lower = upper = np.full(N, 0.2)
    result = QPCascade(max_iter=30).solve(levels, lower, upper)
    np.testing.assert_allclose(result.qdot, 0.2)


def test_posture_cannot_degrade_a_conflicting_grasp_task(ur3):
    """Gripper position towards a point out of reach (bounds active) over a posture that
    pulls elsewhere: the position residual is the same with and without the posture."""
    from manipulation.control import JointLimits, JointTrajectory, PostureTask

    g, h = ur3.grippers["ur3/gripper"], ur3.handles["box/handle"]
    s = state_at(ur3, ur3.q_init, 0.0)
    far = pin.SE3(np.eye(3), np.array([0.0, 0.0, 2.0]))  # 2 m above the handle
    task = RelativePoseTask("reach", TaskFrame(h.name, h.frame_id), TaskFrame(g.name, g.frame_id),
                            PoseInterpolation(far, far, 0.0, 1.0), ConstantGain(5.0), mask=(True,) * 3 + (False,) * 3)
    q_other = ur3.q_init.copy()
    q_other[:6] += np.array([-0.5, 0.4, -0.6, 0.5, 0.7, -0.3])
    posture = PostureTask("posture", JointTrajectory.constant(ur3.model, q_other), ConstantGain(5.0))
    J1, v1, _ = task.linear_equation(s)
    J2, v2, _ = posture.linear_equation(s)
    lower, upper = JointLimits.from_model(ur3.model, 6, 0.002).bounds(s)
    upper = np.minimum(upper, 0.5)  # tighter, so that the bounds are active
    lower = np.maximum(lower, -0.5)
    solver = QPCascade()
    alone = solver.solve([LevelEquation("reach", J1, v1)], lower, upper)
    both = solver.solve([LevelEquation("reach", J1, v1), LevelEquation("posture", J2, v2)], lower, upper)
    assert np.any(np.isclose(np.abs(alone.qdot), 0.5))  # a bound is active
    assert both.residuals[0] == pytest.approx(alone.residuals[0], abs=1e-6)
    assert both.residuals[0] > 1.0  # the target is out of reach
    assert both.residuals[1] < np.linalg.norm(v2) - 0.1  # the posture still got something

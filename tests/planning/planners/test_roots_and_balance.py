"""Both planners with floating roots (pr2_boxes: a planar base) and standing robots
(talos_box: free-flyer root, feet fixed, CoM over them): each plan checked by the
scene-only checker and by check-plan's, the base driving where it must, and the balance
read directly from pinocchio's frames and CoM (no constraint code) at every sample."""

from __future__ import annotations

import numpy as np
import pinocchio as pin
import pytest

from manipulation.planning.planner import plan
from manipulation.planning.validation.check import PlanChecker

from ..conftest import dense_problems, scene_of

BALANCE_TOLERANCE = 1e-3  # m, rad: the projector's threshold is 1e-4 on each leaf


def _valid_plan(problem: str, planner: str, timeout: float):
    scene = scene_of(problem)
    result = plan(scene, planner, seed=0, timeout=timeout)
    assert dense_problems(scene, result) == []
    assert [str(f) for f in PlanChecker(scene).failures(result)] == []
    return scene, result


@pytest.mark.parametrize("planner", ["sequence", "rrt"])
def test_pr2_drives_its_base_to_the_other_table(planner: str) -> None:
    scene, result = _valid_plan("pr2_boxes", planner, timeout=60)
    root = scene.roots["pr2"]
    xy = np.array([w[root.idx_q:root.idx_q + 2] for s in result.segments for w in s.waypoints])
    assert np.ptp(xy[:, 1]) > 1.5  # the tables are 2 m apart: no arm reaches both
    unit = np.array([np.hypot(*w[root.idx_q + 2:root.idx_q + 4]) for s in result.segments for w in s.waypoints])
    np.testing.assert_allclose(unit, 1.0, atol=1e-9)  # (cos, sin) of the yaw, as pinocchio's SE(2)


def test_pr2_base_keeps_its_velocity_limits() -> None:
    scene, result = _valid_plan("pr2_boxes", "sequence", timeout=60)
    root = scene.roots["pr2"]
    v_max = scene.problem.robots["pr2"].root_velocity.linear * scene.problem.planner.max_velocity_scale
    for s in result.segments:
        for (a, ta), (b, tb) in zip(zip(s.waypoints[:-1], s.times[:-1]), zip(s.waypoints[1:], s.times[1:])):
            if tb > ta:
                v = pin.difference(scene.model, a, b)[root.idx_v:root.idx_v + 2] / (tb - ta)
                assert np.max(np.abs(v)) <= v_max * 1.01


def _balance_errors(scene, q: np.ndarray, feet0: dict, com0: np.ndarray) -> float:
    model, data = scene.model, scene.model.createData()
    info = scene.balance["talos"]
    pin.framesForwardKinematics(model, data, q)
    err = max(float(np.max(np.abs(pin.log6(feet0[f].inverse() * data.oMf[f]).vector))) for f in info.foot_frames)
    pin.centerOfMass(model, data, q, True)
    com = data.oMi[info.root_joint].act(data.com[info.root_joint])
    return max(err, float(np.max(np.abs(data.oMf[info.foot_frames[0]].actInv(com) - com0))))


@pytest.mark.slow
def test_talos_keeps_its_balance_along_the_plan() -> None:
    scene, result = _valid_plan("talos_box", "sequence", timeout=120)
    model, data = scene.model, scene.model.createData()
    info = scene.balance["talos"]
    pin.framesForwardKinematics(model, data, scene.q_init)
    feet0 = {f: data.oMf[f].copy() for f in info.foot_frames}
    pin.centerOfMass(model, data, scene.q_init, True)
    com0 = data.oMf[info.foot_frames[0]].actInv(data.oMi[info.root_joint].act(data.com[info.root_joint]))
    worst = 0.0
    for s in result.segments:
        for a, b in zip(s.waypoints[:-1], s.waypoints[1:]):
            for u in (0.0, 0.5, 1.0):
                worst = max(worst, _balance_errors(scene, pin.interpolate(model, a, b, u), feet0, com0))
    assert worst < BALANCE_TOLERANCE
    box = scene.objects["box"]
    final = result.segments[-1].waypoints[-1]
    np.testing.assert_allclose(final[box.idx_q:box.idx_q + 3], scene.q_goal[box.idx_q:box.idx_q + 3], atol=1e-3)

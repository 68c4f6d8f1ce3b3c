"""The visit planner with a mobile base (tiago_panel): the panel is wider than Tiago's
reach, so the base drives more than a metre between the two groups of holes; the plan is
valid (``check-plan``'s checker), the panel never moves, every hole is visited once with
the tool on it at the bottom."""

from __future__ import annotations

from functools import cache

import numpy as np
import pinocchio as pin

from manipulation.graph import compile_graph
from manipulation.planning.planners.visits import is_dwell, transit_costs
from manipulation.planning.problem import PlanningProblem
from manipulation.planning.validation.check import PlanChecker

from tests.bundled import planned

from ..conftest import moves_of, scene_of

HOLES = sorted(f"panel/{side}_{i}" for side in ("left", "right") for i in (1, 2, 3))


@cache
def panel_plan():
    scene = scene_of("tiago_panel")
    return scene, planned("tiago_panel", "sequence", 0, 60)


def _dwells(scene, result):
    graph = compile_graph(scene)
    return [(graph.state(s.from_state).grasps[0][1], s) for s in result.segments if is_dwell(graph, s)]


def test_plan_is_valid_and_returns_home() -> None:
    scene, result = panel_plan()
    assert result.planner == "visit"
    assert [str(f) for f in PlanChecker(scene).failures(result)] == []
    assert np.allclose(result.segments[-1].waypoints[-1], scene.q_init, atol=1e-9)


def test_the_panel_never_moves() -> None:
    scene, result = panel_plan()
    assert {t: d for t, d in moves_of(scene, result, "panel").items() if d >= 1e-9} == {}


def test_every_hole_once_with_the_tool_on_it() -> None:
    scene, result = panel_plan()
    dwells = _dwells(scene, result)
    assert sorted(h for h, _ in dwells) == HOLES
    data = scene.model.createData()
    tool = scene.grippers["tiago/drill"].frame_id
    for hole, s in dwells:
        pin.framesForwardKinematics(scene.model, data, s.waypoints[0])
        tip, frame = data.oMf[tool], data.oMf[scene.handles[hole].frame_id]
        assert np.linalg.norm(tip.translation - frame.translation) < 1e-4, hole
        assert tip.rotation[:, 0] @ frame.rotation[:, 0] > np.cos(1e-3), hole


def test_the_base_drives_more_than_a_metre_between_the_groups() -> None:
    scene, result = panel_plan()
    dwells = _dwells(scene, result)
    groups = [h.split("/")[1].split("_")[0] for h, _ in dwells]
    # the shortest order finishes one group before it drives to the other
    assert sum(a != b for a, b in zip(groups, groups[1:])) == 1
    k = next(i for i in range(1, len(groups)) if groups[i] != groups[i - 1])
    a, b = dwells[k - 1][1].waypoints[0][:2], dwells[k][1].waypoints[0][:2]  # the root's x, y
    assert np.linalg.norm(b - a) > 1.0


def test_transit_costs_take_the_base_yaw_on_its_group() -> None:
    # a planar root's configuration is (x, y, cos, sin): half a turn is pi rad of yaw, not a
    # difference of 2 in cos
    scene = scene_of("tiago_panel")
    pp = PlanningProblem.of(scene, 0, 60)
    turned = scene.q_init.copy()
    turned[2:4] = (-1.0, 0.0)
    cost = transit_costs(pp, [turned])
    v = scene.model.velocityLimit[2] * pp.settings.max_velocity_scale
    a = pp.settings.max_acceleration
    assert cost[0, 1] >= min(np.pi / v + v / a, 2 * np.sqrt(np.pi / a)) - 1e-9
    assert cost.shape == (2, 2) and cost[0, 0] == 0.0


def test_the_plan_file_check_takes_a_planar_root_as_x_y_cos_sin() -> None:
    from manipulation.planning.plan_file import not_unit

    scene = scene_of("tiago_panel")
    q = scene.q_init.copy()
    q[:2] = (0.6, -1.2)  # x, y far from the origin: no norm to keep
    assert not_unit(scene, q) is None
    q[2:4] = (0.9, 0.0)
    assert "tiago/root_joint/cos, tiago/root_joint/sin have norm 0.9" in not_unit(scene, q)

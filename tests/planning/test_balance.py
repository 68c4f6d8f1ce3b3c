"""Balance constraints as the projector keeps them, on talos_box and its variants: the
sliding mode (feet flat on the floor, their relative pose kept, the robot free to slide
and turn) and the support-polygon inequality, each result read back from pinocchio's
frames and CoM directly."""

from __future__ import annotations

import numpy as np
import pinocchio as pin

from manipulation.graph import compile_graph
from manipulation.planning.numerical import GraphConstraints
from manipulation.planning.problem import PlanningProblem
from manipulation.scene import build_scene
from manipulation.spec import load_problem

BALANCE = "balance: {feet: [left_sole_link, right_sole_link], mode: fixed_feet, com: relative}"


def _projected(path, samples: int = 12):
    scene = build_scene(load_problem(path))
    graph = compile_graph(scene)
    cs = GraphConstraints.of(scene, graph).state("free")
    pp = PlanningProblem.of(scene, seed=0, timeout=30, graph=graph)
    out = []
    for _ in range(samples):
        guess = pp.random_robot(pp.q_start)
        # move the stance too: the projection must bring the feet back to the floor
        root = scene.roots["talos"]
        guess[root.idx_q:root.idx_q + 2] += pp.rng.uniform(-0.1, 0.1, 2)
        r = cs.project(guess)
        if r.success:
            out.append(r.q)
    return scene, out


def _feet_and_com(scene, q):
    info = scene.balance["talos"]
    data = scene.model.createData()
    pin.framesForwardKinematics(scene.model, data, q)
    feet = [data.oMf[f].copy() for f in info.foot_frames]
    pin.centerOfMass(scene.model, data, q, True)
    return feet, data.oMi[info.root_joint].act(data.com[info.root_joint])


def test_graph_shows_the_balance_constraints_in_every_state(problem_variant) -> None:
    scene = build_scene(load_problem(problem_variant("talos_box", (BALANCE, BALANCE.replace("fixed_feet", "sliding_feet")))))
    graph = compile_graph(scene)
    names = {"foot-on-ground talos/left_sole_link", "foot-on-ground talos/right_sole_link",
             "feet-relative talos/right_sole_link", "relative-com talos"}
    for state in graph.states:
        assert names <= {c.name for c in state.constraints}, state.name


def test_sliding_feet_stay_flat_on_the_floor_with_their_relative_pose(problem_variant) -> None:
    path = problem_variant("talos_box", (BALANCE, BALANCE.replace("fixed_feet", "sliding_feet")))
    scene, projected = _projected(path)
    assert len(projected) >= 4
    (left0, right0), _ = _feet_and_com(scene, scene.q_init)
    moved = 0.0
    for q in projected:
        (left, right), _ = _feet_and_com(scene, q)
        for foot, foot0 in ((left, left0), (right, right0)):
            assert abs(foot.translation[2] - foot0.translation[2]) < 1e-3
            assert np.linalg.norm(foot.rotation[:, 2] - foot0.rotation[:, 2]) < 1e-3  # flat
        rel, rel0 = left.actInv(right), left0.actInv(right0)
        np.testing.assert_allclose(pin.log6(rel0.inverse() * rel).vector, 0.0, atol=1e-3)
        moved = max(moved, float(np.linalg.norm(left.translation[:2] - left0.translation[:2])))
    assert moved > 1e-2  # the feet slid: they are not fixed


def test_support_polygon_keeps_the_com_inside_the_shrunk_polygon(problem_variant) -> None:
    path = problem_variant("talos_box", (BALANCE, BALANCE.replace("com: relative", "com: support_polygon, margin: 0.01")))
    scene, projected = _projected(path)
    info = scene.balance["talos"]
    assert len(projected) >= 4
    spread = []
    for q in projected:
        (left, _), com = _feet_and_com(scene, q)
        c = left.actInv(com)[:2]
        assert np.all(info.normals @ c <= info.offsets + 1e-3)
        spread.append(c)
    assert np.ptp(np.array(spread), axis=0).max() > 1e-3  # an inequality: the CoM is not pinned

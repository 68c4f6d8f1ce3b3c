"""Plan segments to stacks: the kind of each sub-transition of the graph, and a planned
ur3_box_table executed kinematically by the controller, stack after stack."""

from __future__ import annotations

import json

import numpy as np
import pinocchio as pin
import pytest

from manipulation.control import Controller, stacks_to_json
from manipulation.control.segments import segment_frames, segment_stack
from manipulation.graph import compile_graph


EXPECTED_UR3 = {
    "Loop | f": "transit", "Loop | 0-0": "transfer",
    "ur3/gripper > box/handle | f_01": "grasp", "ur3/gripper > box/handle | f_12": "grasp",
    "ur3/gripper > box/handle | f_23": "lift", "ur3/gripper > box/handle | f_34": "transfer",
    "ur3/gripper < box/handle | 0-0_43": "transfer", "ur3/gripper < box/handle | 0-0_32": "put",
    "ur3/gripper < box/handle | 0-0_21": "release", "ur3/gripper < box/handle | 0-0_10": "release",
}


@pytest.fixture(scope="module")
def ur3_graph(ur3):
    return compile_graph(ur3)


def test_every_sub_transition_has_its_kind(ur3, ur3_graph):
    for name, kind in EXPECTED_UR3.items():
        frames = segment_frames(ur3, ur3_graph, name, ur3.q_init[None])
        assert frames.kind == kind, name
        if kind in ("put", "lift"):
            assert (frames.gripper, frames.surface, frames.support) == ("ur3/gripper", "box/bottom", "table/top")
        if kind in ("grasp", "release"):
            assert (frames.gripper, frames.handle, frames.holder) == ("ur3/gripper", "box/handle", None)


def test_a_second_gripper_makes_a_handover(dual):
    graph = compile_graph(dual)
    frames = segment_frames(dual, graph, "right/gripper > bar/right_end | 0-0_01", dual.q_init[None])
    assert (frames.kind, frames.gripper, frames.handle, frames.holder) == ("handover", "right/gripper", "bar/right_end", "left/gripper")
    frames = segment_frames(dual, graph, "right/gripper < bar/right_end | 0-0:1-1_21", dual.q_init[None])
    assert (frames.kind, frames.holder) == ("release", "left/gripper")


def test_a_magnet_moves_with_the_arm_holding_its_object():
    # an object's pose is an input to the controller (its Jacobian in the joints is zero):
    # a magnet's task frame is carried by the robot gripper holding its cylinder, and a
    # sphere on a magnet by the arm holding that cylinder
    from tests.control.conftest import scene_of

    scene = scene_of("construction_set")
    graph = compile_graph(scene)
    frames = segment_frames(scene, graph, "cylinder0/magnet0 > sphere0/magnet | 0-0:1-4_01", scene.q_init[None])
    assert (frames.kind, frames.gripper, frames.holder, frames.carrier) == ("handover", "cylinder0/magnet0", "r0/gripper", "r1/gripper")
    frames = segment_frames(scene, graph, "r0/gripper > sphere1/handle | 1-4:2-1:3-3_01", scene.q_init[None])
    assert (frames.gripper, frames.holder, frames.carrier) == ("r0/gripper", "r1/gripper", None)


PLAN_KINDS = {
    "ur3_box_table": ["grasp", "grasp", "lift", "transfer", "transfer", "put", "release", "release"],
    "panda_box": ["grasp", "grasp", "lift", "transfer", "transfer", "put", "release", "release", "transit"],
}


def run_plan(scene, graph, plan, settle: float = 0.2):
    """Every segment's stack in turn, integrating the command on the robot joints (the
    objects where the plan has them); yields (stack, outputs of its steps)."""
    dt = 1.0 / scene.problem.controller.rate
    stacks, t0 = [], 0.0
    for k, seg in enumerate(plan.segments):
        stacks.append(segment_stack(scene, graph, seg, start_time=t0, name=f"{k}:{seg.transition}"))
        t0 += float(seg.times[-1]) + settle
    ctrl = Controller.for_scene(scene)
    q = scene.q_init[: scene.robot_slice().stop].copy()
    for stack, nxt in zip(stacks, stacks[1:] + [None]):
        ctrl.set_stack(stack, stack.start)
        until, t, outs = (nxt.start if nxt is not None else stack.end + settle), stack.start, []
        while t < until - 1e-9:
            out = ctrl.step(q, t)
            q = q + dt * out.qdot
            t += dt
            outs.append((q, out))
        yield stack, outs


@pytest.mark.parametrize("problem", ["ur3_box_table", "panda_box"])
def test_a_plan_runs_stack_after_stack(problem):
    from manipulation.planning.planner import plan as make_plan

    from .conftest import scene_of
    scene = scene_of(problem)
    graph = compile_graph(scene)
    plan = make_plan(scene, "sequence", 0, 60.0)
    nq = scene.robot_slice().stop
    lo, hi = scene.model.lowerPositionLimit[:nq], scene.model.upperPositionLimit[:nq]
    kinds, commands, worst_tracking, stacks = [], [], 0.0, []
    for stack, outs in run_plan(scene, graph, plan):
        kinds.append(stack.kind)
        stacks.append(stack)
        for q, out in outs:
            assert np.all(q >= lo - 1e-12) and np.all(q <= hi + 1e-12)
            worst_tracking = max(worst_tracking, float(np.linalg.norm(out.errors["posture"])))
            commands.append(out.qdot)
        assert out.complete, stack.name
    assert kinds == PLAN_KINDS[problem]
    assert worst_tracking < 0.02  # rad: the plan is followed
    assert np.abs(np.diff(np.array(commands), axis=0)).max() < 0.05  # rad/s per period: no jump anywhere
    np.testing.assert_allclose(q, plan.segments[-1].waypoints[-1][:nq], atol=2e-3)
    doc = json.loads(stacks_to_json(stacks))
    assert [s["kind"] for s in doc["stacks"]] == kinds

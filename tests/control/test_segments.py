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

from .conftest import run_closed_loop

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


@pytest.fixture(scope="module")
def ur3_plan(ur3):
    from manipulation.planning.planner import plan
    return plan(ur3, "sequence", 0, 60.0)


def test_a_plan_runs_stack_after_stack(ur3, ur3_graph, ur3_plan):
    dt = 1.0 / ur3.problem.controller.rate
    stacks, t0 = [], 0.0
    for k, seg in enumerate(ur3_plan.segments):
        stacks.append(segment_stack(ur3, ur3_graph, seg, start_time=t0, name=f"{k}:{seg.transition}"))
        t0 += float(seg.times[-1]) + 0.2  # a short settle between segments
    doc = json.loads(stacks_to_json(stacks))
    assert [s["kind"] for s in doc["stacks"]] == [EXPECTED_UR3[s.transition] for s in ur3_plan.segments]

    ctrl = Controller.for_scene(ur3)
    nq = ur3.robot_slice().stop
    q, commands, worst_tracking = ur3.q_init[:nq].copy(), [], 0.0
    lo, hi = ur3.model.lowerPositionLimit[:nq], ur3.model.upperPositionLimit[:nq]
    for stack, nxt in zip(stacks, stacks[1:] + [None]):
        ctrl.set_stack(stack, stack.start)
        until = nxt.start if nxt is not None else stack.end + 0.2
        t = stack.start
        while t < until - 1e-9:
            out = ctrl.step(q, t)  # robot joints only: objects where the plan has them
            q = q + dt * out.qdot
            t += dt
            commands.append(out.qdot)
            assert np.all(q >= lo - 1e-12) and np.all(q <= hi + 1e-12)
            worst_tracking = max(worst_tracking, float(np.linalg.norm(out.errors["posture"])))
        assert out.complete, stack.name
    jumps = np.abs(np.diff(np.array(commands), axis=0)).max()
    assert worst_tracking < 0.02  # rad: the plan is followed
    assert jumps < 0.05  # rad/s per control period: no jump at any boundary
    final = ctrl.stack.model_configuration(ctrl.stack.end)
    np.testing.assert_allclose(q, final[:nq], atol=2e-3)

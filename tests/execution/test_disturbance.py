"""Disturbances: reading them, drawing them inside the plan's segments, and applying them
in the simulator as the world would (moved, let go, not drawn)."""

from __future__ import annotations

import math

import numpy as np
import pytest

from manipulation.execution import classify
from manipulation.execution.disturbance import (BadDisturbance, DisturbanceSchedule, parse_disturbance,
                                                parse_disturbance_range, random_disturbance, segment_windows)
from manipulation.simulation import Simulator, build_mujoco_model
from tests.execution.conftest import graph_of, plan_of, scene_of


def test_parse_each_kind_and_write_it_back() -> None:
    push = parse_disturbance("box:push:0.08,0.05,30deg@t=3.0", ["box"])
    assert (push.kind, push.at, push.segment) == ("push", 3.0, None)
    assert (push.push.dx, push.push.dy, push.push.dyaw) == pytest.approx((0.08, 0.05, math.radians(30)))
    drop = parse_disturbance("box:drop@segment=5", ["box"])
    assert (drop.kind, drop.segment, drop.at) == ("drop", 5, None)
    hide = parse_disturbance("box:occlude@t=2..6.5", ["box"])
    assert (hide.at, hide.until) == (2.0, 6.5)
    for d in (push, drop, hide):
        assert parse_disturbance(d.text(), ["box"]) == d


@pytest.mark.parametrize("text", ["box:push@t=1", "box:drop:0,0,0@t=1", "box:shake@t=1", "cup:drop@t=1", "box:drop",
                                  "box:occlude@t=3..2", "box:drop@t=1..2", "box:drop@segment=-1", "box:push:1,2@t=0"])
def test_bad_disturbances_name_the_fix(text: str) -> None:
    with pytest.raises(BadDisturbance, match="disturb") as e:
        parse_disturbance(text, ["box"])
    assert e.value.exit_code == 2


def test_occlusions_in_time_and_at_a_segment_start_and_end() -> None:
    hide = parse_disturbance("box:occlude@t=2..6", ["box"])
    assert not hide.starts(1.99, 9) and hide.starts(2.0, 0) and not hide.ends(5.9, 0) and hide.ends(6.0, 0)
    seg = parse_disturbance("box:occlude@segment=1", ["box"])
    assert not seg.starts(100.0, 0) and seg.starts(0.0, 1) and not seg.ends(0.0, 1) and seg.ends(0.0, 2)


def test_random_draws_fall_inside_the_first_segment_of_their_kind() -> None:
    scene, plan = scene_of("panda_box"), plan_of("panda_box")
    windows = segment_windows(scene, classify(graph_of("panda_box"), scene, plan), plan)
    assert windows[0][1] == 0.0 and all(b >= a for _, a, b in windows)
    rng = np.random.default_rng(0)
    push = parse_disturbance_range("push:0.10,30deg@approach")
    draws = [random_disturbance("box", push, windows, rng) for _ in range(50)]
    approach = next((a, b) for k, a, b in windows if k == "approach")
    assert all(approach[0] < d.at < approach[1] for d in draws)
    assert max(math.hypot(d.push.dx, d.push.dy) for d in draws) <= 0.10
    drop = random_disturbance("box", parse_disturbance_range("drop@transfer"), windows, rng)
    transfer = next((a, b) for k, a, b in windows if k == "transfer" and b > a)  # not the zero-length one
    assert transfer[0] < drop.at < transfer[1]
    hide = random_disturbance("box", parse_disturbance_range("occlude:2@approach"), windows, rng)
    assert hide.until - hide.at == pytest.approx(2.0)
    with pytest.raises(BadDisturbance, match="no handover segment"):
        random_disturbance("box", parse_disturbance_range("drop@handover"), windows, rng)
    for text in ("push:0.1@approach", "occlude:0@approach", "drop:1@transfer", "drop@somewhere"):
        with pytest.raises(BadDisturbance, match="disturb-range"):
            parse_disturbance_range(text)


def test_the_schedule_moves_lets_go_and_hides_in_the_simulator() -> None:
    scene = scene_of("panda_box")
    mj = build_mujoco_model(scene)
    events = tuple(parse_disturbance(t, ["box"]) for t in ("box:push:0.05,0,0deg@t=0.1", "box:occlude@t=0.1..0.2"))
    with Simulator(mj) as sim:
        before = sim.object_pose("box").translation.copy()
        schedule = DisturbanceSchedule(events, sim, scene)
        schedule.step(0.05, 0)
        assert not schedule.applied
        seen = sim.render("scene")
        schedule.step(0.1, 0)
        assert sim.object_pose("box").translation == pytest.approx(before + [0.05, 0, 0])
        hidden = sim.render("scene")
        sim.set_object_pose("box", sim.object_pose("box"))  # the same place: only the marker differs
        assert np.abs(hidden.astype(int) - sim.render("scene").astype(int)).max() == 0
        schedule.step(0.2, 0)
        shown = sim.render("scene")
        assert np.abs(shown.astype(int) - hidden.astype(int)).max() > 100  # the black and white plate is back
        assert len(schedule.applied) == 3 and seen.shape == shown.shape
        sim.reset()  # a new run on the same model draws the markers
        assert mj.model.geom_group[mj.marker_geoms["box/top"]] == 1


def test_a_drop_opens_the_fingers_that_hold_the_object() -> None:
    scene = scene_of("panda_box")
    with Simulator(build_mujoco_model(scene)) as sim:
        assert sim.grippers_holding("box") == []
        sim.close_fingers("panda/hand")
        assert sim.grippers_holding("box") == []  # closed, but far from the box
        handle_in_box = sim.object_pose("box").actInv(sim.handle_pose("box/top"))
        sim.set_object_pose("box", sim.gripper_pose("panda/hand") * handle_in_box.inverse())  # between the fingers
        assert sim.grippers_holding("box") == ["panda/hand"]
        schedule = DisturbanceSchedule((parse_disturbance("box:drop@segment=0", ["box"]),), sim, scene)
        schedule.step(0.0, 0)
        fingers = sim.mj.fingers["panda/hand"]
        assert np.allclose(sim.data.ctrl[list(fingers.actuators)], fingers.open)

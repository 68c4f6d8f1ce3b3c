"""Monitors: each alarm fires past its threshold and not before."""

from __future__ import annotations

import math
from types import SimpleNamespace

import numpy as np
import pinocchio as pin

from manipulation.execution.monitors import FINGER_SLIP, JUMP, PLACE_PIXEL, PLACED, TUBE, SegmentMonitor


def _pose(x: float, yaw: float = 0.0) -> pin.SE3:
    return pin.SE3(pin.utils.rpyToMatrix(0, 0, yaw), np.array([x, 0.0, 0.0]))


def test_off_plan_past_the_tube_only() -> None:
    m = SegmentMonitor({"box": _pose(0.0)})
    assert m.check_vision({"box": _pose(0.9 * TUBE[0])}, {"box": "vision"}) is None
    m = SegmentMonitor({"box": _pose(0.0)})
    assert m.check_vision({"box": _pose(0.0, 1.1 * TUBE[1])}, {"box": "vision"}).cause == "off_plan"
    # a held estimate (the marker hidden) or the model's pose is not a measurement
    assert SegmentMonitor({"box": _pose(0.0)}).check_vision({"box": _pose(1.0)}, {"box": "hold"}) is None


def test_a_jump_between_frames_is_a_motion() -> None:
    m = SegmentMonitor({"box": _pose(0.0)})
    x = 0.0
    for _ in range(5):  # moving by less than the gate each frame, within the tube
        x += 0.8 * JUMP[0]
        assert m.check_vision({"box": _pose(x)}, {"box": "vision"}) is None or x > TUBE[0]
    m = SegmentMonitor({"box": _pose(0.0)})
    m.check_vision({"box": _pose(0.0)}, {"box": "vision"})
    alarm = m.check_vision({"box": _pose(1.5 * JUMP[0])}, {"box": "vision"})
    assert alarm.cause == "moved" and alarm.obj == "box" and "30 mm" in alarm.message


class FakeSim:
    def __init__(self, fingers: np.ndarray, weld: bool = True) -> None:
        self.mj = SimpleNamespace(fingers={"hand": None})
        self._fingers, self._weld = fingers, weld

    def finger_positions(self, g: str) -> np.ndarray:
        return self._fingers

    def weld_active(self, g: str, h: str) -> bool:
        return self._weld


def test_grasp_lost_from_the_fingers_or_the_weld() -> None:
    settled = np.array([0.025, 0.025])
    held = {"hand": ("box/top", "box", settled)}
    assert SegmentMonitor.check_grasps(FakeSim(settled + 0.5 * FINGER_SLIP), held) is None
    alarm = SegmentMonitor.check_grasps(FakeSim(settled + [0.0, 1.5 * FINGER_SLIP]), held)
    assert alarm.cause == "grasp_lost" and alarm.gripper == "hand" and alarm.obj == "box"
    assert SegmentMonitor.check_grasps(FakeSim(settled + 1.0), {"hand": ("box/top", "box", None)}) is None  # not settled
    welded = {"arm/tool": ("box/top", "box", None)}
    assert SegmentMonitor.check_grasps(FakeSim(settled, weld=True), welded) is None
    assert SegmentMonitor.check_grasps(FakeSim(settled, weld=False), welded).cause == "grasp_lost"
    assert math.isclose(FINGER_SLIP, 0.005)


def test_misplaced_past_half_the_goal_tolerance_and_only_from_a_fine_view() -> None:
    fine, coarse = {"box": 0.5 * PLACE_PIXEL}, {"box": 2.0 * PLACE_PIXEL}
    assert SegmentMonitor.check_placed("box", _pose(0.0), {"box": _pose(0.8 * PLACED[0])}, fine) is None
    alarm = SegmentMonitor.check_placed("box", _pose(0.0), {"box": _pose(2.0 * PLACED[0])}, fine)
    assert alarm.cause == "misplaced" and alarm.obj == "box" and "5.0 mm" in alarm.message
    assert SegmentMonitor.check_placed("box", _pose(0.0), {"box": _pose(0.0, 1.5 * PLACED[1])}, fine).cause == "misplaced"
    # a camera whose pixel at the marker is coarser than PLACE_PIXEL does not judge it; nor does none
    assert SegmentMonitor.check_placed("box", _pose(0.0), {"box": _pose(2.0 * PLACED[0])}, coarse) is None
    assert SegmentMonitor.check_placed("box", _pose(0.0), {}, fine) is None

"""The report's verdict: 5 mm and 3 degrees, nothing dropped, no failure."""

from __future__ import annotations

import math

import numpy as np
import pinocchio as pin

from manipulation.execution.report import ExecutionReport, Failure, ObjectResult, SegmentRecord, pose_error


def report(**objects: ObjectResult) -> ExecutionReport:
    r = ExecutionReport("plan.json", "p.yaml", "0" * 64, True, "qp_cascade", [])
    r.objects.update(objects)
    return r


def test_success_needs_every_object_within_5_mm_and_3_degrees() -> None:
    assert report(box=ObjectResult(0.0049, math.radians(2.9), False)).success
    assert not report(box=ObjectResult(0.0051, 0.0, False)).success
    assert not report(box=ObjectResult(0.001, math.radians(3.1), False)).success
    assert not report(box=ObjectResult(0.001, 0.0, True)).success  # dropped on the way, even if it landed well
    assert not report().success  # nothing judged is not a success


def test_a_failure_is_not_a_success_and_is_written() -> None:
    r = report(box=ObjectResult(0.001, 0.0, False))
    r.failure = Failure(2, "t", "lift:a->b", "dropped", "segment 2: dropped.")
    doc = r.to_dict()
    assert doc["success"] is False and doc["failure"]["reason"] == "dropped"
    assert doc["format"] == "manip-execution-report/1"


def test_pose_error_and_segment_statistics() -> None:
    goal = pin.SE3(np.eye(3), np.array([0.3, 0.1, 0.02]))
    actual = pin.SE3(pin.utils.rpyToMatrix(0, 0, 0.1), np.array([0.303, 0.104, 0.02]))
    dp, da = pose_error(actual, goal)
    assert math.isclose(dp, 0.005) and math.isclose(da, 0.1)
    seg = SegmentRecord(0, "t", "grasp", 0.0, 0.0, 1.0, end=1.2)
    for e in (0.0, 0.003, 0.004):
        seg.add_tracking(e)
    d = seg.to_dict()
    assert d["tracking_error"]["max"] == 0.004 and math.isclose(d["tracking_error"]["rms"], math.sqrt(0.000025 / 3))
    assert math.isclose(d["extra_time"], 0.2) and math.isclose(d["duration"], 1.2)

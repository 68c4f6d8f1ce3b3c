"""The marker filter: smoothing, outlier rejection, and each lost-marker policy, on
synthetic poses and on rendered frames where the marker is occluded or out of view."""

from __future__ import annotations

import numpy as np
import pinocchio as pin
import pytest

from manipulation.simulation import Simulator
from manipulation.vision import FilterSettings, Intrinsics, MarkerDetector, MarkerLost, PoseFilter
from tests.vision.conftest import marker_scene, pose_error

MODEL = pin.SE3(np.eye(3), np.array([0.5, 0.0, 0.0]))
TRUE = pin.SE3(pin.utils.rotate("z", 0.2), np.array([0.51, 0.01, 0.0]))


def _shifted(pose: pin.SE3, dx: float) -> pin.SE3:
    return pin.SE3(pose.rotation, pose.translation + [dx, 0.0, 0.0])


def test_before_the_first_sighting_the_model_is_used_whatever_the_policy():
    for policy in ("hold", "model", "stop"):
        e = PoseFilter("m", FilterSettings(marker_lost=policy)).update(0.0, None, MODEL)
        assert e.source == "model" and e.pose == MODEL and e.last_seen is None


def test_smoothing_converges_to_a_steady_measurement():
    f = PoseFilter("m", FilterSettings(smoothing=0.5))
    f.update(0.0, TRUE, MODEL)
    target = _shifted(TRUE, 0.004)
    errors = [pose_error(target, f.update(0.03 * k, target, MODEL).pose)[0] for k in range(1, 12)]
    assert errors[0] == pytest.approx(0.002, rel=1e-6)  # half way after one frame
    assert errors[-1] < 1e-5 and all(a > b for a, b in zip(errors, errors[1:]))


def test_a_single_outlier_is_rejected_and_a_confirmed_jump_is_taken():
    f = PoseFilter("m", FilterSettings(marker_lost="hold", hold_time=1.0, confirm_frames=3))
    f.update(0.0, TRUE, MODEL)
    wild = _shifted(TRUE, 0.1)
    e = f.update(0.03, wild, MODEL)
    assert e.source == "hold" and e.pose == TRUE  # treated as a frame without the marker
    assert f.update(0.06, TRUE, MODEL).source == "vision"
    # the object really moved: three consistent frames far from the estimate
    sources = [f.update(0.09 + 0.03 * k, wild, MODEL).source for k in range(3)]
    assert sources == ["hold", "hold", "vision"]
    assert pose_error(wild, f.update(0.2, wild, MODEL).pose)[0] < 1e-9


def test_hold_keeps_the_last_estimate_then_stops():
    f = PoseFilter("box/tag", FilterSettings(marker_lost="hold", hold_time=0.5))
    f.update(1.0, TRUE, MODEL)
    e = f.update(1.4, None, MODEL)
    assert e.source == "hold" and e.pose == TRUE and e.last_seen == 1.0
    with pytest.raises(MarkerLost, match=r"marker 'box/tag' has not been seen for 0.60 s.*hold_time 0.5"):
        f.update(1.6, None, MODEL)


def test_frames_that_know_why_the_marker_is_unseen_do_not_spend_the_hold_time():
    f = PoseFilter("box/tag", FilterSettings(marker_lost="hold", hold_time=0.5))
    f.update(1.0, TRUE, MODEL)
    for k in range(1, 60):  # the robot's arm on the line of sight for 2 s
        assert f.update(1.0 + 0.033 * k, None, MODEL, explained=True).source == "hold"
    e = f.update(3.3, None, MODEL)  # the arm gone, still unseen: hold_time counts from there
    assert e.source == "hold" and e.pose == TRUE and e.last_seen == 1.0
    with pytest.raises(MarkerLost, match=r"not been seen for 2.90 s \(last seen at t = 1.00 s, hidden by the robot until"):
        f.update(3.9, None, MODEL)


def test_model_policy_falls_back_to_the_model_and_back_to_vision():
    f = PoseFilter("m", FilterSettings(marker_lost="model"))
    f.update(0.0, TRUE, MODEL)
    assert f.update(5.0, None, MODEL).source == "model"
    e = f.update(5.1, TRUE, MODEL)
    assert e.source == "vision" and pose_error(TRUE, e.pose)[0] < 1e-12


def test_stop_policy_stops_at_once():
    f = PoseFilter("m", FilterSettings(marker_lost="stop"))
    f.update(0.0, TRUE, MODEL)
    with pytest.raises(MarkerLost, match="marker_lost is 'stop'"):
        f.update(0.033, None, MODEL)


def test_settings_from_the_problem_file():
    scene, _ = marker_scene(marker_lost="model", hold_time=0.2)
    s = FilterSettings.from_execution(scene.problem.execution)
    assert (s.marker_lost, s.hold_time) == ("model", 0.2)


# ------------------------------------------------------------------ rendered frames
def _occlude(sim: Simulator, marker: str, hidden: bool) -> None:
    sim.model.geom_rgba[sim.mj.marker_geoms[marker], 3] = 0.0 if hidden else 1.0


def _out_of_view(sim: Simulator, placement: pin.SE3) -> None:
    sim.set_object_pose("box", pin.SE3(placement.rotation, placement.translation + [0.0, 0.6, 0.0]))


@pytest.mark.parametrize("policy", ["hold", "model", "stop"])
@pytest.mark.parametrize("how", ["occluded", "out of view"])
def test_lost_marker_in_rendered_frames(policy, how):
    scene, mj = marker_scene(marker_lost=policy, hold_time=0.1)
    settings = FilterSettings.from_execution(scene.problem.execution)
    detector = MarkerDetector(scene.markers.values(), Intrinsics.from_mujoco(mj.model, mj.camera_ids["cam"]))
    body_marker = scene.model.frames[scene.markers["box/tag"].frame_id].placement
    model_pose = pin.SE3(np.eye(3), np.array([0.03, 0.0, 0.0])) * body_marker  # where the plan believes the marker is
    f = PoseFilter("box/tag", settings)
    period = 1.0 / 30.0
    with Simulator(mj) as sim:
        placement = sim.object_pose("box")

        def frame(k: int):
            seen = detector.detect(sim.render("cam"), sim.camera_pose("cam")).get("box/tag")
            return f.update(k * period, None if seen is None else seen.world_marker, model_pose)

        for k in range(3):
            assert frame(k).source == "vision"
        tracked = frame(3).pose
        if how == "occluded":
            _occlude(sim, "box/tag", True)
        else:
            _out_of_view(sim, placement)
        try:
            if policy == "stop":
                with pytest.raises(MarkerLost):
                    frame(4)
                return
            lost = [frame(k) for k in (4, 5)]  # 0.033 and 0.067 s after the last sighting
            if policy == "model":
                assert all(e.source == "model" and e.pose == model_pose for e in lost)
                assert frame(20).source == "model"  # no time limit
            else:
                assert all(e.source == "hold" and e.pose == tracked for e in lost)
                with pytest.raises(MarkerLost, match="hold_time 0.1"):
                    frame(7)
        finally:
            _occlude(sim, "box/tag", False)

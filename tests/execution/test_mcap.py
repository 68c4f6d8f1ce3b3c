"""The run's MCAP: the channels Foxglove recognizes, one joint state and one set of
transforms per sample of simulated time, the images the executor rendered with the
markers it detected, the task errors, and no file when the run is abandoned."""

from __future__ import annotations

import json

import cv2
import numpy as np
import pytest

from manipulation.cli import main
from manipulation.execution.mcap import RATE, RunRecorder
from manipulation.foxglove_log import McapLog
from manipulation.simulation import Simulator, build_mujoco_model
from tests.execution.conftest import scene_of
from tests.mcap_files import channels, messages

FOXGLOVE = {"/scene": "foxglove.SceneUpdate", "/joint_states": "foxglove.JointStates", "/tf": "foxglove.FrameTransforms"}
CAMERA = {"image": "foxglove.CompressedImage", "calibration": "foxglove.CameraCalibration",
          "markers": "foxglove.ImageAnnotations"}


@pytest.mark.slow
def test_a_run_with_vision_records_states_images_detections_and_errors(panda_box_plan, tmp_path) -> None:
    path, report = tmp_path / "run.mcap", tmp_path / "report.json"
    assert main(["execute", str(panda_box_plan), "--vision", "on", "--mcap", str(path), "-o", str(report), "-q"]) == 0
    doc = json.loads(report.read_text())
    found = channels(path)
    expected = {**FOXGLOVE, **{f"/cameras/{c}/{k}": s for c in ("scene", "wrist") for k, s in CAMERA.items()},
                "/markers/detected": "foxglove.SceneUpdate", "/execution/errors": "manip.TaskErrors",
                "/execution/segment": "manip.ExecutedSegment", "/execution/result": "manip.ExecutionResult"}
    assert {t: c.schema for t, c in found.items()} == expected
    samples = found["/joint_states"].count
    assert found["/tf"].count == samples
    assert samples == int(doc["simulated_s"] * RATE + 1e-6) + 1  # at the first step, then every 1/RATE s
    for c in ("scene", "wrist"):
        assert found[f"/cameras/{c}/image"].count == found[f"/cameras/{c}/calibration"].count == found[f"/cameras/{c}/markers"].count
    assert found["/cameras/scene/image"].count + found["/cameras/wrist/image"].count == doc["perception"]["frames"]
    assert found["/markers/detected"].count > 0
    assert found["/execution/segment"].count == len(doc["segments"]) and found["/execution/result"].count == 1

    t, state = messages(path, "/joint_states")[-1]
    assert t == pytest.approx(doc["simulated_s"], abs=1 / RATE)
    assert {"panda/panda_joint1", "panda/panda_finger_joint1"} <= {j.name for j in state.joints}
    _, tf = messages(path, "/tf")[-1]
    frames = {x.child_frame_id: x for x in tf.transforms}
    assert {"panda/panda_link0", "panda/panda_hand", "box/base_link", "camera/scene", "camera/wrist"} <= set(frames)
    assert all(x.parent_frame_id == "world" for x in frames.values())
    box = frames["box/base_link"].translation
    scene = scene_of("panda_box")
    goal = scene.object_pose(scene.q_goal, "box").translation
    assert np.linalg.norm(np.array([box.x, box.y, box.z]) - goal) == pytest.approx(doc["objects"]["box"]["position_error"], abs=1e-6)

    _, image = messages(path, "/cameras/scene/image")[0]
    assert image.format == "jpeg" and image.frame_id == "camera/scene"
    assert cv2.imdecode(np.frombuffer(image.data, np.uint8), cv2.IMREAD_COLOR).shape == (480, 640, 3)
    annotated = [m for _, m in messages(path, "/cameras/scene/markers") if m.points]
    assert annotated and len(annotated[0].points[0].points) == 4  # a marker's four corners
    errors = [e for _, e in messages(path, "/execution/errors")]
    assert [e["segment"] for e in errors] == sorted(e["segment"] for e in errors)
    assert {e["segment"] for e in errors} == set(range(len(doc["segments"])))
    assert all(e["posture"] is not None and "posture" in e["tasks"] for e in errors)
    _, result = messages(path, "/execution/result")[0]
    assert result["success"] is True


def test_without_vision_the_cameras_are_rendered_at_their_rate(tmp_path) -> None:
    scene = scene_of("panda_box")
    mj = build_mujoco_model(scene)
    path = tmp_path / "run.mcap"
    recorder = RunRecorder(path, scene, mj, render_cameras=True)
    with Simulator(mj) as sim:
        for k in range(1, 101):  # 0.2 s at 500 Hz
            sim.step(1)
            recorder(sim, k * 0.002)
    recorder.close()
    found = channels(path)
    assert found["/joint_states"].count == found["/tf"].count == 21  # at 0.002 s, then 100 Hz up to 0.2 s
    assert found["/cameras/scene/image"].count == found["/cameras/wrist/image"].count == 7  # 30 Hz
    assert "/markers/detected" not in found


def test_an_abandoned_recording_leaves_no_file(tmp_path) -> None:
    scene = scene_of("ur3_box_table")
    recorder = RunRecorder(tmp_path / "run.mcap", scene, build_mujoco_model(scene))
    recorder.close(keep=False)
    old = tmp_path / "old.mcap"
    old.write_bytes(b"before")
    with pytest.raises(KeyboardInterrupt):
        with McapLog(old) as log:
            log.log_json("/x", "x", {"type": "object"}, {"a": 1}, 0.0)
            raise KeyboardInterrupt
    assert old.read_bytes() == b"before"
    assert sorted(p.name for p in tmp_path.iterdir()) == ["old.mcap"]

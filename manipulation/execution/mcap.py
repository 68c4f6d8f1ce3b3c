"""An MCAP recording of a run that Foxglove plays with no configuration: what the
simulator did (joint states, the world pose of every link, object and camera), what the
cameras saw and the markers detected in it, and the task errors, on simulated time.

Channels (Foxglove schemas, protobuf; ours as JSON):

- ``/joint_states`` ``foxglove.JointStates``: every robot joint of the simulator, fingers
  included (rad, m; rad/s, m/s), ``rate`` times per simulated second;
- ``/tf`` ``foxglove.FrameTransforms``: ``world -> `` each body (``<robot>/<link>``,
  ``<object>/base_link``, ...) and each camera's optical frame, at the same samples;
- ``/scene`` ``foxglove.SceneUpdate``: the collision geometry on those frames, once;
- ``/cameras/<name>/image`` ``foxglove.CompressedImage`` (JPEG) with
  ``/cameras/<name>/calibration`` ``foxglove.CameraCalibration`` and
  ``/cameras/<name>/markers`` ``foxglove.ImageAnnotations`` (detected corners): every image
  the executor rendered (vision on), or each camera at its rate (vision off);
- ``/markers/detected`` ``foxglove.SceneUpdate``: each detected marker at its measured
  world pose;
- ``/execution/errors`` (JSON ``manip.TaskErrors``): the task errors every
  ``record_every`` control steps; ``/execution/segment`` (JSON ``manip.ExecutedSegment``)
  at each segment's start; ``/execution/result`` (JSON, the report's summary) at the end.
"""

from __future__ import annotations

from pathlib import Path

import numpy as np
import pinocchio as pin

from manipulation.foxglove_log import WORLD, McapLog, frame_transforms, joint_states, json_schema, pose_message, timestamp
from manipulation.scene.entities import body_frames, frame_poses, scene_update

RATE = 100.0  # Hz: samples of the joint states and transforms
JPEG_QUALITY = 85
DETECTION_LIFETIME = 0.2  # s a detected marker stays drawn
MARKER_COLOR = (0.1, 0.8, 0.2, 0.8)

ERRORS_SCHEMA = json_schema("manip.TaskErrors", {
    "segment": {"type": "integer"}, "transition": {"type": "string"}, "kind": {"type": "string"},
    "transition_position": {"type": ["number", "null"], "description": "m"},
    "transition_orientation": {"type": ["number", "null"], "description": "rad"},
    "posture": {"type": "number", "description": "rad"},
    "tasks": {"type": "object", "additionalProperties": {"type": ["number", "null"]}, "description": "error norm per task"},
})
SEGMENT_SCHEMA = json_schema("manip.ExecutedSegment", {
    "index": {"type": "integer"}, "transition": {"type": "string"}, "kind": {"type": "string"},
    "start": {"type": "number", "description": "s, simulated"}})
RESULT_SCHEMA = {"title": "manip.ExecutionResult", "type": "object", "description": "the execution report's summary"}


class RunRecorder:
    """Pass it as the executor's ``on_step`` (``__call__``), ``on_image`` and ``on_trace``;
    :meth:`close` finishes the file and moves it into place (or removes it)."""

    def __init__(self, path: str | Path, scene, mj, rate: float = RATE, render_cameras: bool = False) -> None:
        import mujoco

        self.scene, self.mj = scene, mj
        self.period = 1.0 / rate
        self.samples = 0
        self.images = 0
        self._segment = -1
        model = mj.model
        hinge_slide = (int(mujoco.mjtJoint.mjJNT_HINGE), int(mujoco.mjtJoint.mjJNT_SLIDE))
        joints = [j for j in range(model.njnt) if int(model.jnt_type[j]) in hinge_slide]
        self._joint_names = [mujoco.mj_id2name(model, mujoco.mjtObj.mjOBJ_JOINT, j) for j in joints]
        self._qpos = np.array([model.jnt_qposadr[j] for j in joints], dtype=int)
        self._qvel = np.array([model.jnt_dofadr[j] for j in joints], dtype=int)
        frames = body_frames(scene)
        cameras = {scene.model.frames[c.frame_id].name: c.name for c in scene.cameras.values()}
        self._bodies = {n: b for n in frames if n not in cameras and (b := mujoco.mj_name2id(model, mujoco.mjtObj.mjOBJ_BODY, n)) >= 0}
        self._cameras = cameras  # frame name -> camera name
        self._other = {n: i for n, i in frames.items() if n not in self._bodies and n not in cameras}
        self._data = scene.model.createData()
        self._camera_frame = {c: f for f, c in cameras.items()}
        self._calibration = {c.name: self._calibration_of(c.name) for c in scene.cameras.values()}
        self._feeds = {c.name: [1.0 / c.rate, 0] for c in scene.cameras.values()} if render_cameras else {}
        self.log = McapLog(path)
        try:
            self.log.log("/scene", scene_update(scene), 0.0)
        except BaseException:
            self.log.close(keep=False)
            raise

    def _calibration_of(self, camera: str) -> dict:
        from manipulation.vision import Intrinsics

        k = Intrinsics.from_mujoco(self.mj.model, self.mj.camera_ids[camera])
        return {"width": k.width, "height": k.height, "K": k.K.ravel().tolist(),
                "P": np.hstack((k.K, np.zeros((3, 1)))).ravel().tolist()}

    # ------------------------------------------------------------------ state
    def __call__(self, sim, t: float) -> None:
        # sample n is the first step at or after n periods (counted, not summed: no drift)
        if t + 1e-9 >= self.samples * self.period:
            self.log.log("/joint_states", joint_states(t, self._joint_names, sim.data.qpos[self._qpos], sim.data.qvel[self._qvel]), t)
            self.log.log("/tf", frame_transforms(t, self._poses(sim)), t)
            self.samples += 1
        for camera, feed in self._feeds.items():
            period, rendered = feed
            if t + 1e-9 >= rendered * period:
                feed[1] += 1
                self.on_image(camera, t, sim.render(camera), {})

    def _poses(self, sim) -> dict[str, pin.SE3]:
        """World poses from the simulator: its bodies and cameras (the ground truth)."""
        data = sim.data
        poses = {n: pin.SE3(data.xmat[b].reshape(3, 3).copy(), data.xpos[b].copy()) for n, b in self._bodies.items()}
        poses.update({f: sim.camera_pose(c) for f, c in self._cameras.items()})
        if self._other:
            poses.update(frame_poses(self.scene, self._data, sim.configuration(), self._other))
        return poses

    # ------------------------------------------------------------------ vision
    def on_image(self, camera: str, t: float, image: np.ndarray, observations: dict) -> None:
        """An image ``camera`` rendered at ``t`` and the markers detected in it."""
        import cv2
        from foxglove.messages import CameraCalibration, CompressedImage

        frame = self._camera_frame[camera]
        ok, jpeg = cv2.imencode(".jpg", cv2.cvtColor(image, cv2.COLOR_RGB2BGR), [cv2.IMWRITE_JPEG_QUALITY, JPEG_QUALITY])
        if not ok:
            return
        stamp = timestamp(t)
        image_message = CompressedImage(timestamp=stamp, frame_id=frame, data=jpeg.tobytes(), format="jpeg")
        self.log.log(f"/cameras/{camera}/image", image_message, t)
        c = self._calibration[camera]
        self.log.log(f"/cameras/{camera}/calibration",
                     CameraCalibration(timestamp=stamp, frame_id=frame, width=c["width"], height=c["height"],
                                       distortion_model="plumb_bob", D=[0.0] * 5, K=c["K"],
                                       R=[1.0, 0, 0, 0, 1.0, 0, 0, 0, 1.0], P=c["P"]), t)
        self.log.log(f"/cameras/{camera}/markers", _corner_annotations(t, observations), t)
        if observations:
            self.log.log("/markers/detected", self._detections(t, observations), t)
        self.images += 1

    def _detections(self, t: float, observations: dict):
        from foxglove.messages import Color, CubePrimitive, Duration, SceneEntity, SceneUpdate, Vector3

        color = Color(**dict(zip("rgba", MARKER_COLOR)))
        life = int(DETECTION_LIFETIME * 1e9)
        entities = []
        for name, obs in observations.items():
            s = self.scene.markers[name].size
            cube = CubePrimitive(pose=pose_message(obs.world_marker), size=Vector3(x=s, y=s, z=0.002), color=color)
            entities.append(SceneEntity(timestamp=timestamp(t), frame_id=WORLD, id=name, cubes=[cube],
                                        lifetime=Duration(sec=0, nsec=life), frame_locked=False))
        return SceneUpdate(entities=entities)

    # ------------------------------------------------------------------ errors
    def on_trace(self, t: float, sample: dict) -> None:
        """The task errors the executor sampled at ``t``; a segment's first sample also
        says which transition runs."""
        if sample["segment"] != self._segment:
            self._segment = sample["segment"]
            segment = {"index": sample["segment"], "transition": sample["transition"], "kind": sample["kind"], "start": t}
            self.log.log_json("/execution/segment", "manip.ExecutedSegment", SEGMENT_SCHEMA, segment, t)
        self.log.log_json("/execution/errors", "manip.TaskErrors", ERRORS_SCHEMA, sample, t)

    def finish(self, report) -> None:
        """Log the summary of ``report`` (the execution report) at its end time."""
        summary = report.to_dict()
        summary.pop("segments")
        self.log.log_json("/execution/result", "manip.ExecutionResult", RESULT_SCHEMA, summary, report.simulated_s)

    def close(self, keep: bool = True) -> None:
        """Finish the file and move it into place (``keep``), or remove it."""
        self.log.close(keep)


def _corner_annotations(t: float, observations: dict):
    """``foxglove.ImageAnnotations``: each marker's outline and name. Foxglove puts the
    origin at the top-left pixel's corner, OpenCV at its centre: half a pixel apart."""
    from foxglove.messages import Color, ImageAnnotations, Point2, PointsAnnotation, PointsAnnotationType, TextAnnotation

    color = Color(**dict(zip("rgba", MARKER_COLOR)))
    outlines, texts = [], []
    for name, obs in observations.items():
        corners = [Point2(x=float(u) + 0.5, y=float(v) + 0.5) for u, v in obs.corners]
        outlines.append(PointsAnnotation(timestamp=timestamp(t), type=PointsAnnotationType.LineLoop, points=corners,
                                         outline_color=color, thickness=2.0))
        texts.append(TextAnnotation(timestamp=timestamp(t), position=corners[0], text=name, font_size=14.0,
                                    text_color=color))
    return ImageAnnotations(points=outlines, texts=texts)

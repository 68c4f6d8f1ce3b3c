"""An MP4 of the run, rendered offscreen (EGL) from the problem's first fixed camera, or
from a free camera looking at the workspace when the problem declares none."""

from __future__ import annotations

import os
import tempfile
from pathlib import Path

import numpy as np

FPS = 30
SIZE = (640, 480)  # the model's offscreen buffer


class VideoRecorder:
    """Call it every control step with ``(sim, t)``; it renders a frame every 1/FPS s.
    ``close`` moves the finished file into place (never a half-written video)."""

    def __init__(self, path: str | Path, scene, sim_model) -> None:
        import cv2
        import mujoco

        self.path = Path(path)
        self.path.parent.mkdir(parents=True, exist_ok=True)
        fd, self._tmp = tempfile.mkstemp(prefix=f".{self.path.stem}.", suffix=".mp4", dir=self.path.parent)
        os.close(fd)
        self._writer = cv2.VideoWriter(self._tmp, cv2.VideoWriter_fourcc(*"mp4v"), FPS, SIZE)
        self._renderer = mujoco.Renderer(sim_model, height=SIZE[1], width=SIZE[0])
        # the problem's cameras are placed for marker detection, close to the objects: a
        # person watching wants the whole scene
        self._camera = self._free_camera(scene, mujoco)
        self._next = 0.0
        self.frames = 0

    @staticmethod
    def _free_camera(scene, mujoco):
        """Looking down at the robots' bases and the objects' start and goal, from far
        enough to frame them all."""
        points = [scene.object_pose(q, o).translation for q in (scene.q_init, scene.q_goal) for o in scene.objects]
        points += [scene.model.jointPlacements[j].translation for j in range(1, scene.model.njoints)
                   if scene.model.parents[j] == 0 and scene.model.joints[j].shortname() != "JointModelFreeFlyer"]
        points = np.array(points)
        cam = mujoco.MjvCamera()
        cam.lookat[:] = points.mean(axis=0) + np.array([0.0, 0.0, 0.25])
        cam.distance = 1.2 * float(np.ptp(points, axis=0).max()) + 0.8
        cam.azimuth, cam.elevation = 135.0, -30.0
        return cam

    def __call__(self, sim, t: float) -> None:
        import cv2

        if t + 1e-9 < self._next:
            return
        self._next += 1.0 / FPS
        camera = sim.mj.camera_ids[self._camera] if isinstance(self._camera, str) else self._camera
        self._renderer.update_scene(sim.data, camera=camera)
        self._writer.write(cv2.cvtColor(self._renderer.render(), cv2.COLOR_RGB2BGR))
        self.frames += 1

    def close(self, keep: bool = True) -> None:
        self._writer.release()
        self._renderer.close()
        if keep:
            mask = os.umask(0)
            os.umask(mask)
            os.chmod(self._tmp, 0o666 & ~mask)  # mkstemp made it private
            os.replace(self._tmp, self.path)
        else:
            Path(self._tmp).unlink(missing_ok=True)

"""An MP4 of the run, rendered offscreen (EGL) from a free camera looking at the
workspace, encoded as H.264 in yuv420p (what browsers, chat and issue trackers play)
through PyAV's bundled libx264: no system ffmpeg.

One frame every ``1/fps`` s of simulated time, and the stream's rate is ``fps``, so the
video plays at the speed of the run. H.264 in yuv420p halves the chroma resolution, so
both sides of the image are even (rounded down)."""

from __future__ import annotations

from pathlib import Path

import numpy as np

from manipulation.io import AtomicFile

FPS = 30
SIZE = (640, 480)  # within the model's offscreen buffer
CRF = 23  # libx264's constant quality (0 lossless .. 51); 23 is its default, ~1-2 Mbit/s here
PRESET = "veryfast"  # encoding speed against size: the render, not the encoder, should cost the time


def even_size(size: tuple[int, int]) -> tuple[int, int]:
    """``(width, height)`` rounded down to even numbers (at least 2), as yuv420p needs."""
    return max(2, size[0] - size[0] % 2), max(2, size[1] - size[1] % 2)


class VideoRecorder:
    """Call it every control step with ``(sim, t)``; it renders a frame every 1/``fps`` s.
    ``close`` moves the finished file into place (never a half-written video)."""

    def __init__(self, path: str | Path, scene, sim_model, fps: int = FPS, size: tuple[int, int] = SIZE) -> None:
        import av
        import mujoco

        self.path = Path(path)
        self.fps = int(fps)
        width, height = even_size(size)
        self._file = AtomicFile(self.path, suffix=".mp4")
        # faststart: the index goes before the frames, so a browser plays while downloading
        self._container = av.open(str(self._file.tmp), "w", format="mp4", options={"movflags": "+faststart"})
        self._stream = self._container.add_stream("libx264", rate=self.fps)
        self._stream.width, self._stream.height = width, height
        self._stream.pix_fmt = "yuv420p"
        self._stream.options = {"crf": str(CRF), "preset": PRESET}
        self._renderer = mujoco.Renderer(sim_model, height=height, width=width)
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
        import av

        if t + 1e-9 < self._next:
            return
        self._next += 1.0 / self.fps
        self._renderer.update_scene(sim.data, camera=self._camera)
        frame = av.VideoFrame.from_ndarray(self._renderer.render(), format="rgb24")
        frame.pts = self.frames  # in 1/fps units: one frame per 1/fps s of simulated time
        for packet in self._stream.encode(frame):
            self._container.mux(packet)
        self.frames += 1

    def close(self, keep: bool = True) -> None:
        """Finish the file and move it into place (``keep``), or remove it."""
        try:
            if keep:
                for packet in self._stream.encode():  # flush the encoder's delayed frames
                    self._container.mux(packet)
        except BaseException:
            keep = False
            raise
        finally:
            self._container.close()
            self._renderer.close()
            self._file.commit() if keep else self._file.discard()

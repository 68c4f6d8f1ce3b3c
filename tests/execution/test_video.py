"""The run's video: H.264 in yuv420p (what browsers play), one frame per 1/fps s of
simulated time, even sides, and no file at all when the run is abandoned."""

from __future__ import annotations

import av
import numpy as np

from manipulation.execution.video import VideoRecorder, even_size
from manipulation.simulation import Simulator, build_mujoco_model
from tests.execution.conftest import scene_of


def _record(path, seconds: float, fps: int = 30, size=(640, 480), keep: bool = True) -> int:
    scene = scene_of("ur3_box_table")
    mj = build_mujoco_model(scene)
    recorder = VideoRecorder(path, scene, mj.model, fps=fps, size=size)
    dt = 0.002
    with Simulator(mj) as sim:
        q = sim.configuration()
        for k in range(1, int(round(seconds / dt)) + 1):
            q[0] = 0.5 + 0.5 * k * dt  # the base joint turns: frames differ
            sim.command(q)
            sim.step(1)
            recorder(sim, k * dt)
    recorder.close(keep=keep)
    return recorder.frames


def test_video_is_h264_yuv420p_at_the_run_rate(tmp_path) -> None:
    path = tmp_path / "run.mp4"
    frames = _record(path, 0.99, fps=25, size=(321, 241))
    assert frames == 25  # at the first step, then every 0.04 s up to 0.96 s
    with av.open(str(path)) as video:
        stream = video.streams.video[0]
        assert stream.codec_context.name == "h264"
        assert stream.codec_context.pix_fmt == "yuv420p"
        assert (stream.width, stream.height) == (320, 240)  # rounded down to even
        assert stream.average_rate == 25
        images = [f.to_ndarray(format="rgb24") for f in video.decode(video=0)]
    assert len(images) == frames
    assert images[0].std() > 5  # not blank
    assert np.abs(images[-1].astype(float) - images[0]).mean() > 1  # the robot moved


def test_an_abandoned_video_leaves_no_file(tmp_path) -> None:
    _record(tmp_path / "run.mp4", 0.2, keep=False)
    assert list(tmp_path.iterdir()) == []


def test_even_size() -> None:
    assert even_size((641, 480)) == (640, 480) and even_size((1, 1)) == (2, 2)

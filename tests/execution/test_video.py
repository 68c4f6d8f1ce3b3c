"""The run's video: H.264 in yuv420p (what browsers play), one frame per 1/fps s of
simulated time, even sides, and no file at all when the run is abandoned."""

from __future__ import annotations

import shutil

import av
import numpy as np
import pytest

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


# plays the video in a page and reports what the browser made of it
PLAY = """async (src) => {
  const v = document.createElement('video'); v.muted = true; document.body.appendChild(v);
  const loaded = new Promise((done) => { v.onloadeddata = () => done(true); v.onerror = () => done(false); });
  v.src = src;
  if (!(await loaded)) return {error: v.error ? v.error.code : -1};
  await v.play(); await new Promise((done) => setTimeout(done, 300));
  return {width: v.videoWidth, height: v.videoHeight, duration: v.duration, time: v.currentTime};
}"""


@pytest.mark.slow
def test_chromium_plays_the_video(tmp_path) -> None:
    browser = shutil.which("chromium") or shutil.which("chromium-browser")
    if browser is None:
        pytest.skip("no Chromium on this machine (Debian's 'chromium' package)")
    playwright = pytest.importorskip("playwright.sync_api", reason="playwright is not installed")
    frames = _record(tmp_path / "run.mp4", 0.99, fps=25)
    with playwright.sync_playwright() as p:
        chromium = p.chromium.launch(executable_path=browser, args=["--no-sandbox"])
        try:
            page = chromium.new_page()
            page.goto(tmp_path.as_uri() + "/")
            played = page.evaluate(PLAY, (tmp_path / "run.mp4").as_uri())
        finally:
            chromium.close()
    assert "error" not in played, f"Chromium refused the video (MediaError {played.get('error')})"
    assert (played["width"], played["height"]) == (640, 480)
    assert played["duration"] == pytest.approx(frames / 25, abs=0.05)
    assert played["time"] > 0  # it played

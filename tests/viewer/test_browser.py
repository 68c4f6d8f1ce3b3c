"""``manip view`` in a real browser: headless Chromium (Debian's ``chromium`` package)
driven by Playwright opens the page of a served plan, waits for the scene, checks from
screenshots that the robot is drawn, moves the timeline and sees the state text change;
then Ctrl-C stops the server.

Run as a script, it writes the screenshot of ``docs/viewer.png``:
``python tests/viewer/test_browser.py PLAN_OR_REPORT OUT.png TIME``."""

from __future__ import annotations

import io
import os
import re
import select
import signal
import socket
import subprocess
import sys
import time
from collections.abc import Iterator
from contextlib import contextmanager
from pathlib import Path

import numpy as np
import pytest

CHROMIUM = Path("/usr/bin/chromium")
ROOT = Path(__file__).resolve().parents[2]
VIEWPORT = {"width": 1100, "height": 700}
DOCS_VIEWPORT = {"width": 1500, "height": 860}
URL_LINE = re.compile(r"at (http://\S+)")
START_TIMEOUT_S = 60
SCENE_CLIP = {"x": 0, "y": 160, "width": 680, "height": 540}  # left of the control panel, below the notices
CHANGED_PIXEL = 30  # summed RGB difference that counts as a changed pixel
WHOLE_S = 3.0  # s a first shot of the scene stays unchanged: it was drawn whole already


def _free_port() -> int:
    with socket.socket() as s:
        s.bind(("127.0.0.1", 0))
        return s.getsockname()[1]


@contextmanager
def served(file: Path) -> Iterator[tuple[subprocess.Popen, str]]:
    """``manip view FILE`` running in a process of its own, and the URL it printed."""
    env = {**os.environ, "PYTHONPATH": str(ROOT) + os.pathsep + os.environ.get("PYTHONPATH", "")}
    # Ctrl-C as a terminal gives it, even when these tests run in the background of a
    # shell without job control (the children would inherit SIGINT ignored)
    proc = subprocess.Popen([sys.executable, "-m", "manipulation", "view", str(file), "--port", str(_free_port())],
                            stdout=subprocess.PIPE, stderr=subprocess.STDOUT, text=True, env=env, cwd=ROOT,
                            preexec_fn=lambda: signal.signal(signal.SIGINT, signal.SIG_DFL))
    try:
        ready, _, _ = select.select([proc.stdout], [], [], START_TIMEOUT_S)
        assert ready, f"manip view printed no URL within {START_TIMEOUT_S} s"
        line = proc.stdout.readline()
        match = URL_LINE.search(line)
        assert match, f"manip view printed {line!r} then {proc.stdout.read() if proc.poll() is not None else ''}"
        yield proc, match.group(1)
    finally:
        if proc.poll() is None:
            proc.kill()
            proc.wait()


def _pixels(png: bytes) -> np.ndarray:
    from PIL import Image

    return np.asarray(Image.open(io.BytesIO(png)).convert("RGB"), dtype=int)


def changed_fraction(a: bytes, b: bytes) -> float:
    """The fraction of pixels whose colour differs between two screenshots."""
    return float(np.mean(np.abs(_pixels(a) - _pixels(b)).sum(axis=2) > CHANGED_PIXEL))


def _scene_shot(page) -> bytes:
    """The part of the 3D view that no panel or notice covers."""
    return page.screenshot(clip=SCENE_CLIP)


def _scene_when(page, done, timeout_s: float = 15.0) -> bytes:
    """A screenshot of the scene once ``done(shot)`` holds and the renderer settled (two
    shots in a row agree); the last shot if that does not happen in time."""
    deadline = time.monotonic() + timeout_s
    last = _scene_shot(page)
    while time.monotonic() < deadline:
        time.sleep(0.4)
        shot = _scene_shot(page)
        if done(shot) and changed_fraction(shot, last) < 1e-4:
            return shot
        last = shot
    return last


def _open(browser, url: str, viewport: dict = VIEWPORT):
    page = browser.new_page(viewport=viewport)
    page.goto(url)
    page.get_by_text(re.compile(r"segment 1 of \d+")).wait_for(timeout=30_000)
    page.locator("canvas").first.wait_for(timeout=30_000)
    return page


def _state_text(page) -> str:
    """The state panel's paragraph (the bold 'segment k of n' and the lines after it)."""
    return page.get_by_text(re.compile(r"segment \d+ of \d+")).first.locator("xpath=..").inner_text()


@pytest.fixture(scope="module")
def browser():
    if not CHROMIUM.exists():
        pytest.skip(f"no Chromium at {CHROMIUM}: install Debian's chromium package (apt-get install chromium)")
    playwright = pytest.importorskip("playwright.sync_api", reason="playwright is not installed: pip install -e '.[viewer]'")
    with playwright.sync_playwright() as p:
        b = p.chromium.launch(executable_path=str(CHROMIUM))
        yield b
        b.close()


@pytest.mark.slow
def test_the_robot_is_drawn_and_the_timeline_moves_the_state(browser, ur3_plan: Path) -> None:
    with served(ur3_plan) as (proc, url):
        # the meshes stream in after the page is up: on a loaded machine two equal shots
        # of a half-drawn (or empty) scene came before the robot. Wait for the scene to
        # differ from its first shot, or to stay as it was for WHOLE_S (it was whole
        # already: the whole timeout was spent waiting for nothing), and on a machine loaded
        # enough that the robot was still not drawn, load the page again.
        for attempt in range(2):
            page = _open(browser, url)
            first, opened = _scene_shot(page), time.monotonic()
            drawn = _scene_when(page, lambda shot: changed_fraction(shot, first) > 0.02 or time.monotonic() - opened > WHOLE_S,
                                timeout_s=20.0 + 20.0 * attempt)
            page.get_by_text("show", exact=True).click()
            robots = page.locator("label", has_text="robots").first
            robots.click()  # hide the robot: the empty table is left
            without_robot = _scene_when(page, lambda shot: changed_fraction(shot, drawn) > 0.01)
            if changed_fraction(drawn, without_robot) > 0.01:
                break
            page.close()
        assert changed_fraction(drawn, without_robot) > 0.01
        robots.click()
        back = _scene_when(page, lambda shot: changed_fraction(shot, drawn) < 1e-3)
        assert changed_fraction(drawn, back) < 1e-3

        before = _state_text(page)
        assert before.startswith("segment 1 of")
        page.get_by_role("slider").first.focus()
        page.keyboard.press("End")  # the end of the timeline
        page.get_by_text(re.compile(r"segment (\d+) of \1\b")).wait_for(timeout=10_000)
        after = _state_text(page)
        assert after != before and "transition" in after
        moved = _scene_when(page, lambda shot: changed_fraction(shot, drawn) > 0.002)
        assert changed_fraction(drawn, moved) > 0.002  # the box is elsewhere

        proc.send_signal(signal.SIGINT)
        out, err = proc.communicate(timeout=30)
        assert proc.returncode == 0, err
        assert "stopped" in out


@pytest.mark.slow
def test_the_exported_page_plays_from_disk(browser, ur3_plan: Path, tmp_path: Path) -> None:
    from manipulation.cli import main

    page_file = tmp_path / "plan.html"
    assert main(["view", str(ur3_plan), "--export", str(page_file), "--port", str(_free_port())]) == 0
    page = browser.new_page(viewport=VIEWPORT)
    page.goto(page_file.as_uri())
    clock = page.locator(".mantine-NumberInput-input").first  # the playback bar's time
    clock.wait_for(timeout=30_000)
    first_time, first = float(clock.input_value()), _scene_shot(page)
    # it plays by itself (in a loop): the time moves, and the scene with it
    deadline = time.monotonic() + 60.0  # a loaded machine renders the first frames slowly
    while changed_fraction(first, _scene_shot(page)) <= 0.002:
        assert time.monotonic() < deadline, "the exported page does not play"
        time.sleep(0.3)
    assert float(clock.input_value()) != first_time
    page.close()


def screenshot(file: Path, out: Path, at: float) -> None:
    """Write the viewer's page for ``file`` at time ``at`` to ``out``."""
    from playwright.sync_api import sync_playwright

    with served(file) as (proc, url), sync_playwright() as p:
        b = p.chromium.launch(executable_path=str(CHROMIUM))
        page = _open(b, url, DOCS_VIEWPORT)
        for close in page.locator(".mantine-Notification-closeButton").all():
            close.click()  # the software-rendering notice of a headless browser
        time_input = page.locator(".mantine-NumberInput-input").first
        time_input.fill(f"{at:g}")
        time_input.press("Enter")
        page.get_by_text(re.compile(rf"t = {at:.2f} of")).wait_for(timeout=10_000)
        _scene_when(page, lambda shot: True)
        page.screenshot(path=str(out))
        b.close()
        proc.send_signal(signal.SIGINT)
        proc.communicate(timeout=30)


if __name__ == "__main__":
    screenshot(Path(sys.argv[1]), Path(sys.argv[2]), float(sys.argv[3]))

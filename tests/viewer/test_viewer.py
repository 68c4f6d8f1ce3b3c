"""The viewer's page built on a viser server (no browser): what it shows for a problem,
a plan and a run, without Graphviz, and ``--export``'s self-contained page."""

from __future__ import annotations

import base64
import contextlib
import io
import json
import re
import socket
import time
from pathlib import Path

import numpy as np
import pytest

from manipulation.cli import main
from manipulation.viewer.app import Viewer
from manipulation.viewer.camera_images import IMAGE_WIDTH
from manipulation.viewer.sources import open_view_input
from manipulation.viewer.timeline import RunTimeline

from .conftest import UR3_BOX

viser = pytest.importorskip("viser", reason="viser is not installed: pip install -e '.[viewer]'")


def _free_port() -> int:
    with socket.socket() as s:
        s.bind(("127.0.0.1", 0))
        return s.getsockname()[1]


@pytest.fixture
def server():
    with contextlib.redirect_stdout(io.StringIO()):
        s = viser.ViserServer(host="127.0.0.1", port=_free_port(), verbose=False)
    yield s
    with contextlib.redirect_stdout(io.StringIO()):
        s.stop()


def test_a_problem_shows_init_with_the_goal_as_ghost(server) -> None:
    viewer = Viewer(server, open_view_input(UR3_BOX))
    assert viewer.timeline is None and viewer.drawing.ghost is not None
    box = viewer.drawing.main.handles[next(b.index for b in viewer.drawing.meshes if b.owner == "box")]
    ghost = viewer.drawing.ghost.handles[next(b.index for b in viewer.drawing.meshes if b.owner == "box")]
    scene = viewer.view.scene
    assert np.allclose(box.position, scene.object_pose(scene.q_init, "box").translation)
    assert np.allclose(ghost.position, scene.object_pose(scene.q_goal, "box").translation)
    viewer.close()


def test_a_plan_moves_the_scene_and_the_state_text_with_the_slider(server, ur3_plan: Path) -> None:
    viewer = Viewer(server, open_view_input(ur3_plan))
    first = viewer.status.content
    gripper = next(node for fid, node, group in viewer.drawing.posed if group == "frames")
    start = np.array(gripper.position)
    viewer.slider.value = 0.5 * viewer.timeline.duration
    assert viewer.status.content != first and "transition" in viewer.status.content
    assert not np.allclose(gripper.position, start)
    k = viewer.timeline.segment_at(viewer.slider.value)
    if viewer.svg is not None:
        assert viewer.graph_panel.content == viewer._svg_cache[k]
    viewer.toggle_play()
    assert viewer.playing and viewer.play_button.label == "pause"
    viewer.close()


def test_without_graphviz_the_graph_panel_says_why(server, ur3_plan: Path, monkeypatch) -> None:
    monkeypatch.setattr("manipulation.graph.export.shutil.which", lambda name: None)
    viewer = Viewer(server, open_view_input(ur3_plan))
    assert viewer.svg is None
    viewer.slider.value = 1.0  # the panel stays empty, nothing fails
    viewer.close()


def test_export_writes_a_page_that_embeds_the_recording(ur3_plan: Path, tmp_path: Path, capsys) -> None:
    out = tmp_path / "plan.html"
    assert main(["view", str(ur3_plan), "--export", str(out), "--port", str(_free_port())]) == 0
    frames = int(re.search(r"\((\d+) frames\)", capsys.readouterr().out).group(1))
    duration = sum(s["times"][-1] for s in json.loads(ur3_plan.read_text())["segments"])
    assert frames == pytest.approx(duration * 20, abs=2)
    page = out.read_text()
    embedded = re.search(r'window.__VISER_EMBED_DATA__="([^"]+)"', page)
    assert embedded and len(base64.b64decode(embedded.group(1))) > 100_000  # the meshes and the frames


@pytest.mark.parametrize("content, message", [
    ("not json", "not a JSON file"),
    ('{"format": "manip-bench/1"}', "none that 'manip view' shows"),
    ('{"format": "manip-execution-report/1"}', "invalid report file"),
])
def test_files_of_other_kinds_exit_2(tmp_path: Path, content: str, message: str, capsys) -> None:
    path = tmp_path / "x.json"
    path.write_text(content)
    assert main(["view", str(path)]) == 2
    assert message in capsys.readouterr().err


def test_a_missing_viser_and_a_bad_port_exit_2(ur3_plan: Path, monkeypatch, capsys) -> None:
    assert main(["view", str(ur3_plan), "--port", "80"]) == 2
    assert "1024..65535" in capsys.readouterr().err
    monkeypatch.setitem(__import__("sys").modules, "viser", None)
    assert main(["view", str(ur3_plan)]) == 2
    assert 'pip install -e ".[viewer]"' in capsys.readouterr().err


@pytest.mark.slow
def test_a_report_shows_the_run_beside_the_plan(server, ur3_plan: Path, tmp_path: Path, monkeypatch) -> None:
    monkeypatch.setenv("MUJOCO_GL", "egl")
    report = tmp_path / "report.json"
    assert main(["execute", str(ur3_plan), "-o", str(report), "-q", "--vision", "off"]) == 0
    view = open_view_input(report)
    viewer = Viewer(server, view)
    assert isinstance(viewer.timeline, RunTimeline) and view.report.has_trajectory
    t = 0.5 * viewer.timeline.duration
    simulated, planned = viewer.timeline.frame_at(t)
    assert 0 < np.abs(simulated - planned).max() < 0.05  # the run tracks the plan, not exactly
    viewer.slider.value = t
    assert viewer.error_text.content.startswith("errors at")
    viewer.close()
    doc = json.loads(report.read_text())
    del doc["trace"]  # a report of an older manip
    report.write_text(json.dumps(doc))
    old = Viewer(server, open_view_input(report))
    assert old.drawing.ghost is None and old.timeline.frame_at(t)[1] is None
    old.close()


@pytest.mark.slow
def test_the_cameras_are_rendered_at_the_configuration_shown(server, panda_box_plan: Path, monkeypatch) -> None:
    monkeypatch.setenv("MUJOCO_GL", "egl")
    viewer = Viewer(server, open_view_input(panda_box_plan))

    def rendered(n: int) -> dict:
        deadline = time.monotonic() + 60
        while viewer.images_rendered < n and time.monotonic() < deadline:
            time.sleep(0.05)
        assert viewer.images_rendered >= n, "no camera image was rendered"
        return {name: handle.image.copy() for name, handle in viewer.camera_handles.items()}

    images = rendered(1)
    assert set(images) == set(viewer.view.scene.cameras)
    for name, image in images.items():
        w, h = viewer.view.scene.cameras[name].resolution
        assert image.shape[1] <= IMAGE_WIDTH and abs(image.shape[0] / image.shape[1] - h / w) < 0.02
        assert image.std() > 5  # a picture, not a blank
    viewer.slider.value = viewer.timeline.duration  # the box is at its goal, the arm back home
    later = rendered(viewer.images_rendered + 1)
    assert any(changed(images[n], later[n]) for n in images)
    viewer.close()


def changed(a: np.ndarray, b: np.ndarray) -> bool:
    return float(np.mean(np.abs(a.astype(int) - b.astype(int)).sum(axis=2) > 30)) > 0.01


def _fake_report(tmp_path: Path, plan: Path, sha: str, q: list[list[float]]) -> Path:
    """A report of a run of ``plan`` as far as the viewer reads one."""
    doc = {"format": "manip-execution-report/1", "plan": str(plan), "problem": "p.yaml", "problem_sha256": sha,
           "success": True, "vision": False, "simulated_s": 1.0,
           "segments": [{"index": 0, "transition": "t", "kind": "transit", "start": 0.0, "planned_start": 0.0,
                         "planned_end": 1.0}],
           "trace": {"t": [0.0], "segment": [0], "transition_position": [None], "transition_orientation": [None],
                     "posture": [0.0], "q_t": [0.0] * len(q), "q": q}}
    path = tmp_path / "report.json"
    path.write_text(json.dumps(doc))
    return path


def test_reports_that_do_not_fit_their_plan_exit_2(ur3_plan: Path, tmp_path: Path, capsys) -> None:
    sha = json.loads(ur3_plan.read_text())["problem_sha256"]
    assert main(["view", str(_fake_report(tmp_path, ur3_plan, "0" * 64, []))]) == 2
    assert "another problem" in capsys.readouterr().err
    assert main(["view", str(_fake_report(tmp_path, ur3_plan, sha, [[0.0, 1.0]]))]) == 2
    assert "have 2 values" in capsys.readouterr().err
    assert main(["view", str(_fake_report(tmp_path, tmp_path / "gone.json", sha, []))]) == 2
    assert "--plan PLAN" in capsys.readouterr().err

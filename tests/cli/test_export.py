"""``manip export``: both files written, and exit 2 with a message naming the file for a
missing plan, an unwritable path and nothing asked for, no file left behind."""

from __future__ import annotations

import json
from pathlib import Path

from manipulation.cli import main
from tests.mcap_files import channels


def test_export_writes_the_joint_trajectory_and_the_mcap(panda_box_plan: Path, tmp_path: Path, capsys) -> None:
    trajectory, mcap = tmp_path / "out" / "trajectory.json", tmp_path / "plan.mcap"
    code = main(["export", str(panda_box_plan), "--joint-trajectory", str(trajectory), "--mcap", str(mcap), "--rate", "10"])
    assert code == 0
    doc = json.loads(trajectory.read_text())
    assert doc["format"] == "manip-joint-trajectory/1" and list(doc["trajectories"]) == ["panda"]
    found = channels(mcap)
    assert found["/joint_states"].schema == "foxglove.JointStates" and found["/tf"].count == found["/joint_states"].count
    err = capsys.readouterr().err
    assert str(trajectory) in err and "1 robot," in err and "at 10 Hz" in err


def test_bad_input_exits_2_naming_it(panda_box_plan: Path, tmp_path: Path, capsys) -> None:
    assert main(["export", str(tmp_path / "none.json"), "--mcap", str(tmp_path / "x.mcap")]) == 2
    assert "no such plan file" in capsys.readouterr().err
    assert main(["export", str(panda_box_plan)]) == 2
    assert "--joint-trajectory" in capsys.readouterr().err
    blocker = tmp_path / "file"
    blocker.write_text("")
    for option in ("--mcap", "--joint-trajectory"):
        assert main(["export", str(panda_box_plan), option, str(blocker / "out")]) == 2
        err = capsys.readouterr().err
        assert "cannot write" in err and f"'{blocker}' is a file, not a folder" in err
    assert sorted(p.name for p in tmp_path.iterdir()) == ["file"]


def test_a_plan_without_motion_exits_2(panda_box_plan: Path, tmp_path: Path, capsys) -> None:
    doc = json.loads(panda_box_plan.read_text())
    doc["segments"] = []
    plan = tmp_path / "empty.json"
    plan.write_text(json.dumps(doc))
    assert main(["export", str(plan), "--mcap", str(tmp_path / "x.mcap")]) == 2
    assert "no segment" in capsys.readouterr().err
    assert [p.name for p in tmp_path.iterdir()] == ["empty.json"]


def test_execute_refuses_an_unwritable_recording_before_running(panda_box_plan: Path, tmp_path: Path, capsys) -> None:
    blocker = tmp_path / "file"
    blocker.write_text("")
    assert main(["execute", str(panda_box_plan), "--mcap", str(blocker / "run.mcap"), "--video", str(tmp_path / "v.mp4"), "-q"]) == 2
    assert "cannot write" in capsys.readouterr().err
    assert sorted(p.name for p in tmp_path.iterdir()) == ["file"]  # the video begun is removed too

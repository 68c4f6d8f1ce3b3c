"""``manip execute`` and ``manip bench execute``: reports, exit codes, refused plans."""

from __future__ import annotations

import json
from pathlib import Path

import pytest

from manipulation.cli import main

PROBLEMS = Path(__file__).resolve().parents[2] / "problems"
BOX = str(PROBLEMS / "ur3_box_table.yaml")


@pytest.fixture(scope="module")
def box_plan(tmp_path_factory) -> Path:
    path = tmp_path_factory.mktemp("plans") / "box.json"
    assert main(["plan", BOX, "-o", str(path), "--seed", "1", "-q"]) == 0
    return path


def test_a_plan_for_another_problem_is_refused(box_plan: Path, tmp_path: Path, capsys) -> None:
    report = tmp_path / "report.json"
    code = main(["execute", str(box_plan), "--problem", str(PROBLEMS / "panda_box.yaml"), "-o", str(report), "-q"])
    assert code == 2
    err = capsys.readouterr().err
    assert "SHA-256" in err and "manip plan" in err
    assert not report.exists()


@pytest.mark.parametrize("content", ["not json", '{"format": "manip-plan/1"}'])
def test_corrupt_plan_files_exit_2(tmp_path: Path, content: str, capsys) -> None:
    plan = tmp_path / "plan.json"
    plan.write_text(content)
    assert main(["execute", str(plan), "-q"]) == 2
    assert str(plan) in capsys.readouterr().err


def test_missing_plan_and_bad_perturbation_exit_2(box_plan: Path, tmp_path: Path, capsys) -> None:
    assert main(["execute", str(tmp_path / "none.json"), "-q"]) == 2
    assert "no such plan file" in capsys.readouterr().err
    assert main(["execute", str(box_plan), "--perturb", "cup:0,0,0", "-q"]) == 2
    assert "no object 'cup'" in capsys.readouterr().err


@pytest.mark.slow
def test_execute_writes_report_plot_and_stacks(box_plan: Path, tmp_path: Path) -> None:
    report, plot, stacks = tmp_path / "r.json", tmp_path / "e.png", tmp_path / "s.json"
    video = tmp_path / "run.mp4"
    code = main(["execute", str(box_plan), "-o", str(report), "--plot", str(plot), "--dump-stacks", str(stacks),
                 "--video", str(video), "-q"])
    assert code == 0
    doc = json.loads(report.read_text())
    assert doc["format"] == "manip-execution-report/1" and doc["success"] is True
    assert doc["objects"]["box"]["position_error"] < 0.005
    assert [s["kind"] for s in doc["segments"]][:3] == ["approach", "grasp", "lift"]
    assert all({"max", "rms"} <= set(s["tracking_error"]) for s in doc["segments"])
    dumped = json.loads(stacks.read_text())
    assert len(dumped["stacks"]) == len(doc["segments"])
    assert [lv["name"] for lv in dumped["stacks"][1]["levels"]] == ["hard_limits", "transition", "posture"]
    assert plot.read_bytes()[:4] == b"\x89PNG"
    import av

    with av.open(str(video)) as container:
        stream = container.streams.video[0]
        assert (stream.codec_context.name, stream.codec_context.pix_fmt) == ("h264", "yuv420p")
        frames = [f.to_ndarray(format="rgb24") for f in container.decode(video=0)]
    assert len(frames) >= 30 * doc["simulated_s"] * 0.95  # one frame per 1/30 s of simulated time
    assert frames[0].std() > 5  # not a blank image


@pytest.mark.slow
def test_a_failed_execution_exits_4_naming_the_segment(box_plan: Path, tmp_path: Path, capsys) -> None:
    report = tmp_path / "r.json"
    code = main(["execute", str(box_plan), "--perturb", "box:0.03,0,0", "-o", str(report), "-q"])
    assert code == 4
    err = capsys.readouterr().err
    assert "grasp missed" in err and "segment 1" in err
    doc = json.loads(report.read_text())
    assert doc["success"] is False and doc["failure"]["reason"] == "grasp_missed"


@pytest.mark.slow
def test_bench_execute_prints_trials_and_a_summary(capsys) -> None:
    code = main(["bench", "execute", BOX, "--trials", "1", "--vision", "off", "--perturb-range", "0.001,0.5deg", "--seed", "1"])
    assert code == 0
    lines = [json.loads(x) for x in capsys.readouterr().out.splitlines()]
    assert len(lines) == 2 and lines[0]["trial"] == 0 and lines[0]["vision"] is False
    assert lines[-1]["summary"] is True and lines[-1]["vision_off"]["success_rate"] == 1.0


def test_a_plan_whose_problem_is_gone_asks_for_it(box_plan: Path, tmp_path: Path, capsys) -> None:
    doc = json.loads(box_plan.read_text())
    doc["problem"] = str(tmp_path / "moved.yaml")
    plan = tmp_path / "plan.json"
    plan.write_text(json.dumps(doc))
    assert main(["execute", str(plan), "-q"]) == 2
    assert "--problem" in capsys.readouterr().err


def test_a_bad_disturbance_exits_2(box_plan: Path, capsys) -> None:
    assert main(["execute", str(box_plan), "--disturb", "box:drop@soon", "-q"]) == 2
    assert "--disturb 'box:drop@soon'" in capsys.readouterr().err


@pytest.mark.slow
def test_a_drop_no_camera_sees_stops_with_exit_4(box_plan: Path, tmp_path: Path, capsys) -> None:
    report = tmp_path / "report.json"
    code = main(["execute", str(box_plan), "--disturb", "box:drop@segment=4", "--recover", "-o", str(report), "-q"])
    assert code == 4
    err = capsys.readouterr().err
    assert "no longer held" in err and "no camera saw 'box'" in err
    doc = json.loads(report.read_text())
    assert doc["failure"]["reason"] == "not_seen" and [r["outcome"] for r in doc["recoveries"]] == ["not_seen"]


@pytest.mark.slow
def test_a_box_pushed_off_the_table_is_unreachable_exit_4(tmp_path: Path, capsys) -> None:
    plan = tmp_path / "panda.json"
    assert main(["plan", str(PROBLEMS / "panda_box.yaml"), "-o", str(plan), "--seed", "1", "-q"]) == 0
    report = tmp_path / "report.json"
    code = main(["execute", str(plan), "--disturb", "box:push:0,-0.4,0deg@t=0.5", "--recover", "-o", str(report), "-q"])
    assert code == 4
    err = capsys.readouterr().err
    assert "can no longer be reached" in err
    assert json.loads(report.read_text())["failure"]["reason"] in ("unreachable", "not_seen")


@pytest.mark.slow
def test_bench_execute_runs_the_same_disturbed_draws_with_and_without_recovery(capsys) -> None:
    code = main(["bench", "execute", BOX, "--trials", "1", "--vision", "off", "--recover", "--perturb-range", "0,0deg",
                 "--disturb-range", "drop@transfer", "--seed", "1"])
    assert code == 0
    lines = [json.loads(x) for x in capsys.readouterr().out.splitlines()]
    trials, summary = lines[:-1], lines[-1]
    assert [x["mode"] for x in trials] == ["open_loop", "recovery"]
    assert trials[0]["disturb"] == trials[1]["disturb"] and trials[0]["disturb"][0].startswith("box:drop@t=")
    # no camera sees where the dropped box fell: open loop drops it, recovery stops saying so
    assert trials[0]["failure"]["reason"] == "dropped" and trials[1]["failure"]["reason"] == "not_seen"
    assert summary["recovery"]["recoveries"] == 1 and summary["vision_off"]["success_rate"] == 0.0


def test_the_progress_bar_grows_when_a_recovery_lengthens_the_run() -> None:
    from manipulation.cli.execute import _progress

    update, bar = _progress(2.0, quiet=False)
    try:
        for k in range(1, 60):
            update(0.1 * k)
        assert bar.total > 5.9 > bar.n > 5.7  # past the plan's 2 s: the bar's end moved on
    finally:
        bar.close()

"""``manip graph``: summary and checks, exports, exit codes."""

from __future__ import annotations

import json
import shutil
from pathlib import Path

import pytest

from manipulation.cli import main

PROBLEMS = Path(__file__).resolve().parents[2] / "problems"
BOX = str(PROBLEMS / "ur3_box_table.yaml")


def run(args: list[str], capsys) -> tuple[int, str, str]:
    code = main(["graph", *args])
    out = capsys.readouterr()
    return code, out.out, out.err


def test_summary_lists_states_transitions_and_checks(capsys) -> None:
    code, out, _ = run([str(PROBLEMS / "dual_arm_handover.yaml")], capsys)
    assert code == 0
    assert "init state: free; goal state: free" in out
    assert "left/gripper grasps bar/left_end : right/gripper grasps bar/right_end" in out
    assert "right/gripper > bar/right_end | 0-0   [weight 1]" in out and "via pregrasp\n" in out
    assert "info: 12 states (4 main, 8 waypoint), 36 transitions" in out


def test_json_to_stdout_and_dot_to_file(tmp_path: Path, capsys) -> None:
    code, out, _ = run([BOX, "--json"], capsys)
    assert code == 0
    assert len(json.loads(out)["transitions"]) == 12
    target = tmp_path / "out" / "graph.dot"
    assert run([BOX, "--dot", "-o", str(target)], capsys)[0] == 0
    assert target.read_text().startswith("digraph constraint_graph {")


@pytest.mark.skipif(shutil.which("dot") is None, reason="Graphviz's dot is not installed")
def test_format_from_the_output_suffix(tmp_path: Path, capsys) -> None:
    assert run([BOX, "-o", str(tmp_path / "g.svg")], capsys)[0] == 0
    assert b"<svg" in (tmp_path / "g.svg").read_bytes()
    assert run([BOX, "--png", "-o", str(tmp_path / "g.png")], capsys)[0] == 0
    assert (tmp_path / "g.png").read_bytes().startswith(b"\x89PNG")


@pytest.mark.parametrize("args, message", [
    (["--dot", "--json"], "give one output format"),
    (["--png"], "give the file to write with -o FILE"),
    (["-o", "graph.txt"], "cannot tell the format"),
])
def test_usage_errors(args: list[str], message: str, capsys) -> None:
    code, _, err = run([BOX, *args], capsys)
    assert code == 2 and message in err


def test_missing_file_is_a_problem_error(tmp_path: Path, capsys) -> None:
    code, _, err = run([str(tmp_path / "nope.yaml")], capsys)
    assert code == 2 and "no such file" in err


def test_check_errors_exit_2_and_warnings_exit_1_with_strict(tmp_path: Path, capsys) -> None:
    text = (PROBLEMS / "dual_arm_handover.yaml").read_text()
    rules = "rules:  # first match decides: each gripper holds the end on its own side only\n"
    warned = tmp_path / "warned.yaml"
    warned.write_text(text.replace(rules, rules + "  - {handle: bar/right_end, allow: false}\n"))
    code, out, _ = run([str(warned)], capsys)
    assert code == 0 and "warning: no gripper may grasp handle 'bar/right_end'" in out
    assert run([str(warned), "--strict"], capsys)[0] == 1
    stuck = tmp_path / "stuck.yaml"
    stuck.write_text(text.replace(rules, rules + "  - {allow: false}\n"))
    code, out, _ = run([str(stuck)], capsys)
    assert code == 2 and "error: no gripper may grasp handle 'bar/left_end'" in out
    code, out, err = run([str(stuck), "--json"], capsys)  # the export is still written
    assert code == 2 and json.loads(out)["states"][0]["name"] == "free" and "error:" in err


def test_missing_dot_exit_code(tmp_path: Path, capsys, monkeypatch) -> None:
    monkeypatch.setattr("manipulation.graph.export.shutil.which", lambda name: None)
    code, _, err = run([BOX, "--svg", "-o", str(tmp_path / "g.svg")], capsys)
    assert code == 69 and "Graphviz" in err
    assert not (tmp_path / "g.svg").exists()

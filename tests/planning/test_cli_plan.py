"""``manip plan`` / ``manip check-plan``: exit codes, messages, files."""

import json
import subprocess
import sys
from pathlib import Path

import pytest

from manipulation.cli import main
from manipulation.planning.diagnostics import Diagnostics

from .conftest import PROBLEMS

BOX = PROBLEMS / "ur3_box_table.yaml"


def _variant(tmp_path: Path, old: str, new: str) -> Path:
    text = BOX.read_text()
    assert old in text
    path = tmp_path / "p.yaml"
    path.write_text(text.replace(old, new))
    return path


def test_plan_then_check(tmp_path: Path, capsys) -> None:
    out = tmp_path / "plan.json"
    assert main(["plan", str(BOX), "-o", str(out), "--quiet", "--seed", "2"]) == 0
    d = json.loads(out.read_text())
    assert d["format"] == "manip-plan/1" and d["seed"] == 2 and d["planner"] == "sequence"
    assert d["layout"][-7:] == ["box/x", "box/y", "box/z", "box/qx", "box/qy", "box/qz", "box/qw"]
    assert [s["from_state"] for s in d["segments"]][0] == "free"
    assert main(["check-plan", str(out)]) == 0
    # a waypoint pushed into the table is found and located
    d["segments"][4]["waypoints"][1][1] = 0.3
    out.write_text(json.dumps(d))
    assert main(["check-plan", str(out)]) == 1
    assert "segment 4" in capsys.readouterr().err


def test_start_in_collision_names_the_pair(tmp_path: Path, capsys) -> None:
    path = _variant(tmp_path, "objects: {box: {xyz: [0.2, 0.0, 0.02]}}", "objects: {box: {xyz: [0.2, 0.0, 0.005]}}")
    out = tmp_path / "plan.json"
    assert main(["plan", str(path), "-o", str(out), "--quiet"]) == 2
    assert "box/shape <-> table/shape" in capsys.readouterr().err
    assert not out.exists()


def test_goal_outside_every_surface_names_the_placement(tmp_path: Path, capsys) -> None:
    path = _variant(tmp_path, "objects: {box: {xyz: [0.3, 0.1, 0.02]}}", "objects: {box: {xyz: [0.6, 0.1, 0.02]}}")
    assert main(["plan", str(path), "-o", str(tmp_path / "plan.json"), "--quiet"]) == 2
    err = capsys.readouterr().err
    assert "goal configuration is in no state" in err and "place_box" in err


def test_timeout_gives_a_diagnostic(tmp_path: Path, capsys) -> None:
    out = tmp_path / "plan.json"
    assert main(["plan", str(BOX), "-o", str(out), "--quiet", "--timeout", "0.001", "--planner", "rrt"]) == 3
    err = capsys.readouterr().err
    assert "no plan within the timeout" in err and "What to try" in err
    assert not out.exists()


def test_a_timeout_before_any_attempt_says_so() -> None:
    """With nothing tried, no failure kind is blamed: the hint is the timeout."""
    report = Diagnostics().report()
    assert "(no transition was tried)" in report and "before any transition was tried" in report
    assert "fail most" not in report and "reject most" not in report


def test_interrupt_leaves_no_file(tmp_path: Path, monkeypatch) -> None:
    import manipulation.planning.planner as planner

    def interrupted(*args, **kwargs):
        raise KeyboardInterrupt

    monkeypatch.setattr(planner, "plan", interrupted)
    out = tmp_path / "plan.json"
    assert main(["plan", str(BOX), "-o", str(out), "--quiet"]) == 130
    assert not out.exists()


@pytest.mark.parametrize("planner", ["sequence", "rrt"])
def test_same_seed_same_file(tmp_path: Path, planner: str) -> None:
    """OMPL takes one seed per process: each plan runs in its own."""
    texts = []
    for k in range(2):
        out = tmp_path / f"plan{k}.json"
        subprocess.run([sys.executable, "-m", "manipulation", "plan", str(BOX), "-o", str(out), "--quiet",
                        "--seed", "5", "--planner", planner], check=True)
        texts.append([line for line in out.read_text().splitlines() if not line.startswith((' "solve_s"', ' "total_s"'))])
    assert texts[0] == texts[1]

import json

import numpy as np
import pytest

from manipulation.planning.plan_file import Plan, PlanFileError, Segment, plan_to_text, read_plan, write_plan


def _plan() -> Plan:
    w = np.array([[0.1, 0.2], [1 / 3, -2e-17]])
    return Plan("p.yaml", "ab" * 32, 7, "sequence", 0.5, 1.25, ("a", "b"),
                (Segment("t", "s0", "s1", w, np.array([0.0, 0.75])),))


def test_round_trip_is_exact(tmp_path) -> None:
    path = tmp_path / "plan.json"
    write_plan(path, _plan())
    back = read_plan(path)
    assert back.segments[0].waypoints.tolist() == _plan().segments[0].waypoints.tolist()
    assert back.layout == ("a", "b") and back.seed == 7
    assert json.loads(path.read_text())["format"] == "manip-plan/1"
    assert plan_to_text(back) == path.read_text()  # the text is a function of the plan


def test_wrong_files_are_named(tmp_path) -> None:
    bad = tmp_path / "bad.json"
    bad.write_text("{")
    with pytest.raises(PlanFileError, match="not a JSON plan"):
        read_plan(bad)
    d = json.loads(plan_to_text(_plan()))
    d["format"] = "manip-plan/9"
    bad.write_text(json.dumps(d))
    with pytest.raises(PlanFileError, match="not supported"):
        read_plan(bad)
    d["format"] = "manip-plan/1"
    d["segments"][0]["times"] = [0.0]
    bad.write_text(json.dumps(d))
    with pytest.raises(PlanFileError, match="times"):
        read_plan(bad)
    with pytest.raises(PlanFileError, match="no such plan"):
        read_plan(tmp_path / "missing.json")

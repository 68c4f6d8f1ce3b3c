import json
from pathlib import Path

from manipulation.cli import main

PROBLEMS = Path(__file__).resolve().parents[2] / "problems"


def test_info_json_describes_ur3_box_table(capsys) -> None:
    assert main(["info", "--json", str(PROBLEMS / "ur3_box_table.yaml")]) == 0
    info = json.loads(capsys.readouterr().out)
    assert [e["name"] for e in info["layout"]] == [
        "ur3/shoulder_pan_joint", "ur3/shoulder_lift_joint", "ur3/elbow_joint",
        "ur3/wrist_1_joint", "ur3/wrist_2_joint", "ur3/wrist_3_joint", "box"]
    assert info["layout"][-1]["q"] == [6, 13]
    assert info["layout"][-1]["variables"][3:] == ["box/qx", "box/qy", "box/qz", "box/qw"]
    assert set(info["grippers"]) == {"ur3/gripper"}  # read from the SRDF's <gripper> tag
    assert info["grippers"]["ur3/gripper"]["clearance"] == 0.03
    assert set(info["handles"]) == {"box/handle"}
    assert set(info["contact_surfaces"]) == {"box/bottom", "table/top"}
    assert info["collisions"] == {"init": [], "goal": []}
    assert info["collision_pairs"] > 0
    assert info["objects"]["box"]["movable"] is True


def test_info_text_says_which_objects_are_fixed_in_place(capsys) -> None:
    assert main(["info", str(PROBLEMS / "tiago_panel.yaml")]) == 0
    assert "object panel: mass 8 kg, fixed in place (movable: false)" in capsys.readouterr().out


def test_info_text_names_collisions(tmp_path: Path, capsys) -> None:
    text = (PROBLEMS / "ur3_box_table.yaml").read_text().replace(
        "objects: {box: {xyz: [0.3, 0.1, 0.02]}}", "objects: {box: {xyz: [0.3, 0.1, 0.005]}}")
    path = tmp_path / "p.yaml"
    path.write_text(text)
    assert main(["info", str(path)]) == 0
    out = capsys.readouterr().out
    assert "init: collision-free" in out
    assert "goal: IN COLLISION: box/shape <-> table/shape" in out


def test_validate_every_bundled_problem(capsys) -> None:
    files = sorted(str(p) for p in PROBLEMS.glob("*.yaml"))
    assert main(["validate", *files]) == 0
    out = capsys.readouterr().out
    assert out.count(": ok (") == len(files)

"""Every bad input a user can write gives a located one-paragraph message and exit code 2,
without a traceback (the CLI is tested, not only the library)."""

from __future__ import annotations

from pathlib import Path

import pytest

from manipulation.cli import main

PROBLEMS = Path(__file__).resolve().parents[2] / "problems"
BASE = (PROBLEMS / "ur3_box_table.yaml").read_text()


def run_cli(args: list[str], capsys) -> tuple[int, str]:
    code = main(args)
    captured = capsys.readouterr()
    return code, captured.out + captured.err


def write_variant(tmp_path: Path, old: str, new: str, name: str = "p.yaml") -> Path:
    assert old in BASE, f"fixture text not found: {old!r}"
    path = tmp_path / name
    path.write_text(BASE.replace(old, new, 1))
    return path


def line_of(text: str, fragment: str) -> int:
    return next(i + 1 for i, line in enumerate(text.splitlines()) if fragment in line)


TOWER = (PROBLEMS / "ur3_tower.yaml").read_text()
CONSTRUCTION = (PROBLEMS / "construction_set.yaml").read_text()

STACKING_CASES = {
    # name: (base text, old, new, expected fragments)
    "rule names unknown object gripper": (CONSTRUCTION, "states:  #", "rules: [{gripper: cylinder0/magnet7, handle: sphere0/magnet}]\nstates:  #",
                                          ["'cylinder0/magnet7' names no gripper of object 'cylinder0'", "cylinder0/magnet0"]),
    "object gripper in 'grippers'": (CONSTRUCTION, "states:  #", "grippers:\n  cylinder0/magnet7: {link: base_link}\nstates:  #",
                                     ["is on object 'cylinder0'", "objects.cylinder0.grippers.magnet7"]),
    "gripper grasps its own handle": (CONSTRUCTION, "states:  #", "rules: [{gripper: cylinder0/magnet0, handle: cylinder0/handle}]\nstates:  #",
                                      ["would grasp its own handle 'cylinder0/handle'"]),
    "goal stacks on a too small surface": (TOWER, "    cube_b: {xyz: [0.25, 0.0, 0.06]}", "    cube_b: {xyz: [0.25, 0.015, 0.06]}",
                                           ["too small for its contact polygon 'cube_b/bottom'", "sticks out by 15.0 mm"]),
}
# A on B on A: each cube gets a second upward surface 6 cm below its centre, on which the
# bottom of the cube it sits under rests as well
STACKING_CASES["support cycle in init"] = (
    TOWER.replace("    cube_c: {xyz: [0.3, 0.15, 0.02]}", "    cube_c: {xyz: [0.3, -0.15, 0.06]}"), "      top: {polygon: [[-0.02, -0.02, 0.02], [0.02, -0.02, 0.02], [0.02, 0.02, 0.02], [-0.02, 0.02, 0.02]], rest: false}",
    "      top: {polygon: [[-0.02, -0.02, 0.02], [0.02, -0.02, 0.02], [0.02, 0.02, 0.02], [-0.02, 0.02, 0.02]], rest: false}\n"
    "      lid: {polygon: [[-0.02, -0.02, -0.06], [0.02, -0.02, -0.06], [0.02, 0.02, -0.06], [-0.02, 0.02, -0.06]]}",
    ["stacks objects in a cycle", "Put the bottom object"])


@pytest.mark.parametrize("case", sorted(STACKING_CASES))
def test_bad_stacking_input_is_located_with_exit_2(case, tmp_path, capsys):
    base, old, new, fragments = STACKING_CASES[case]
    assert old in base
    path = tmp_path / "p.yaml"
    path.write_text(base.replace(old, new, 1))
    code, out = run_cli(["graph", str(path)], capsys)
    assert code == 2, out
    assert "Traceback" not in out and f"{path}:" in out
    for f in fragments:
        assert f in out, out


CASES = {
    # name: (old, new, expected fragments of the message)
    "yaml syntax": ("    mass: 0.1\n", "    mass: [0.1\n", ["YAML syntax error"]),
    "missing key": ("    urdf: package://example-robot-data/robots/ur_description/urdf/ur3_gripper.urdf\n", "",
                    ["missing required key 'urdf'", "robots.ur3"]),
    "wrong type": ("    mass: 0.1", "    mass: heavy", ["objects.box.mass", "'heavy'"]),
    "unknown key": ("    mass: 0.1", "    mas: 0.1", ["unknown key 'mas'", "Did you mean 'mass'?"]),
    "unknown robot file": ("ur3_gripper.urdf", "ur3_gripperr.urdf", ["has no file", "ur3_gripperr.urdf"]),
    "package resolves nowhere": ("package://example-robot-data/robots/ur_description/urdf", "package://no_such_pkg/urdf",
                                 ["no package 'no_such_pkg'"]),
    "duplicate names": ("  table:\n", "  box:\n", ["name 'box' is given to", "rename one"]),
    "duplicate key": ("      handle:  #", "      handle: {clearance: 0.1}\n      handle:  #", ["duplicate key 'handle'"]),
    "non-convex polygon": ("[[-0.02, -0.02, -0.02], [-0.02, 0.02, -0.02], [0.02, 0.02, -0.02], [0.02, -0.02, -0.02]]",
                           "[[-0.02, -0.02, -0.02], [-0.02, 0.02, -0.02], [0.0, 0.0, -0.02], [0.02, 0.02, -0.02], [0.02, -0.02, -0.02]]",
                           ["not convex", "box/bottom"]),
    "degenerate polygon": ("[[-0.02, -0.02, -0.02], [-0.02, 0.02, -0.02], [0.02, 0.02, -0.02], [0.02, -0.02, -0.02]]",
                           "[[-0.02, -0.02, -0.02], [0.0, 0.0, -0.02], [0.02, 0.02, -0.02]]", ["degenerate contact polygon"]),
    "zero quaternion": ("pose: {quat: [0, 0.7071067811865476, 0, 0.7071067811865476]}", "pose: {quat: [0, 0, 0, 0]}",
                        ["zero norm"]),
    "init wrong count": ("ur3: [0.5235987755982988, -1.5707963267948966, 1.5707963267948966, 0, 0, 0]",
                         "ur3: [0.5235987755982988, -1.5707963267948966, 1.5707963267948966, 0, 0]",
                         ["needs 6 joint values", "found 5"]),
    "init outside limits": ("ur3: [0.5235987755982988, -1.5707963267948966,", "ur3: [0.5235987755982988, 1.0,",
                            ["outside its limits", "ur3/shoulder_lift_joint"]),
    "gripper on unknown link": ("init:\n", "grippers:\n  ur3/hand: {link: tool00}\ninit:\n", ["no link 'tool00'", "Did you mean 'tool0'?"]),
    "goal names unknown object": ("  objects: {box: {xyz: [0.3, 0.1, 0.02]}}", "  objects: {bx: {xyz: [0.3, 0.1, 0.02]}}",
                                  ["goal names object 'bx'", "objects: box"]),
    "init names unknown object": ("  objects: {box: {xyz: [0.2, 0.0, 0.02]}}", "  objects: {box: {xyz: [0.2, 0.0, 0.02]}, bx: {xyz: [0, 0, 0]}}",
                                  ["object 'bx'"]),
}


@pytest.mark.parametrize("case", sorted(CASES))
def test_bad_input_gives_located_message_and_exit_2(case: str, tmp_path: Path, capsys) -> None:
    old, new, fragments = CASES[case]
    path = write_variant(tmp_path, old, new)
    code, out = run_cli(["validate", str(path)], capsys)
    assert code == 2, out
    assert "Traceback" not in out
    assert str(path) in out
    for fragment in fragments:
        assert fragment in out, f"{fragment!r} not in {out!r}"


def test_unknown_key_is_located_at_its_line(tmp_path: Path, capsys) -> None:
    path = write_variant(tmp_path, "    mass: 0.1", "    mas: 0.1")
    code, out = run_cli(["info", str(path)], capsys)
    assert code == 2
    assert f"{path}:{line_of(path.read_text(), 'mas: 0.1')}:5:" in out


def test_missing_file(capsys) -> None:
    code, out = run_cli(["info", "no/such/problem.yaml"], capsys)
    assert code == 2 and "no such file" in out


def test_init_in_collision_is_a_warning_in_validate_naming_the_pair(tmp_path: Path, capsys) -> None:
    path = write_variant(tmp_path, "  objects: {box: {xyz: [0.2, 0.0, 0.02]}}", "  objects: {box: {xyz: [0.2, 0.0, 0.0]}}")
    code, out = run_cli(["validate", str(path)], capsys)
    assert code == 0
    assert "warning" in out and "init configuration is in collision" in out
    assert "box/shape <-> table/shape" in out or "table/shape <-> box/shape" in out


def test_debug_shows_the_traceback(tmp_path: Path, capsys) -> None:
    path = write_variant(tmp_path, "    mass: 0.1", "    mas: 0.1")
    code, out = run_cli(["--debug", "info", str(path)], capsys)
    assert code == 2 and "Traceback" in out

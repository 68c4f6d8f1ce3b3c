"""Files written to break the reader, and files edited by hand past what they may say:
each ends in exit code 2 with a message naming the file and the line and column (or the
plan's segment and field), quickly and with bounded memory, never an internal error."""

from __future__ import annotations

import json
import math
import time
import tracemalloc
from pathlib import Path

import pytest

from manipulation.cli import main
from manipulation.spec import load_problem, source
from manipulation.spec.loader import MAX_NESTING
from manipulation.spec.resources import resolve_uri

PROBLEMS = Path(__file__).resolve().parents[2] / "problems"
UR3_URDF = "package://example-robot-data/robots/ur_description/urdf/ur3_gripper.urdf"

# nine levels of nine aliases: 9**9 strings once expanded
BILLION_LAUGHS = 'a: &a ["lol","lol","lol","lol","lol","lol","lol","lol","lol"]\n' + "".join(
    f"{x}: &{x} [" + ",".join(f"*{y}" for _ in range(9)) + "]\n" for x, y in zip("bcdefghi", "abcdefgh"))


def run_cli(args: list[str], capsys) -> tuple[int, str]:
    code = main(args)
    captured = capsys.readouterr()
    return code, captured.out + captured.err


def validate(path: Path, capsys) -> tuple[int, str]:
    code, out = run_cli(["validate", str(path)], capsys)
    assert "internal error" not in out and "Traceback" not in out, out
    return code, out


HOSTILE_FILES = {
    # name: (bytes of the file, where the message must point, fragment of the message)
    "alias bomb": (BILLION_LAUGHS.encode(), "5:11", "expands to more than"),
    "deep brackets": (b"robots: " + b"[" * 5000 + b"]" * 5000 + b"\n", f"1:{9 + MAX_NESTING - 1}", "nest more than"),
    "deep mappings": (b"robots: " + b"{a: " * 3000 + b"1" + b"}" * 3000 + b"\n", None, "nest more than"),
    "aliases nesting deep": ((b"a0: &a0 " + b"[" * 60 + b"1" + b"]" * 60 + b"\n"
                              + b"".join(f"a{i}: &a{i} [[*a{i - 1}]]\n".encode() for i in range(1, 40))), None, "nests more than"),
    "recursive anchor": (b"robots: &r {ur3: *r}\n", "1:18", "would contain itself"),
    "control character": (b"robots:\n  ur3: {urdf: x\x01}\n", "2:16", "U+0001"),
    "escape character": (b"name: \x1b[31mred\n", "1:7", "U+001B"),
    "invalid utf-8": (b"robots:\n  ur3:\n    urdf: caf\xe9.urdf\n", "3:14", "0xe9 is not valid UTF-8"),
    "utf-16": ("robots: {}\n".encode("utf-16"), "1:1", "not valid UTF-8"),
    "list as key": (b"robots:\n  [a, b]: 1\n", "2:3", "a key is a list"),
    "duplicate key": (b"robots: {}\nrobots: {}\n", "2:1", "duplicate key 'robots'"),
    "a list that goes on": (b"robots:\n  ur3:\n    urdf: [" + b"0, " * 30_000 + b"0]\n", "3:59991",  # item 19993, the 20001st value
                            "expands to more than 20000 values"),
}


@pytest.mark.parametrize("case", sorted(HOSTILE_FILES))
def test_a_hostile_file_is_refused_at_its_position(case: str, tmp_path: Path, capsys) -> None:
    data, position, fragment = HOSTILE_FILES[case]
    path = tmp_path / "p.yaml"
    path.write_bytes(data)
    started = time.monotonic()
    code, out = validate(path, capsys)
    assert time.monotonic() - started < 5, "refusing a small file takes no time"
    assert code == 2, out
    assert out.startswith(f"error: {path}:{position or ''}"), out
    assert fragment in out, out


def test_the_alias_bomb_of_a_few_hundred_bytes_is_refused_in_bounded_memory(tmp_path: Path) -> None:
    path = tmp_path / "bomb.yaml"
    path.write_text(BILLION_LAUGHS)
    assert path.stat().st_size < 400
    tracemalloc.start()
    try:
        with pytest.raises(Exception, match="expands to more than"):
            load_problem(path)
        peak = tracemalloc.get_traced_memory()[1]
    finally:
        tracemalloc.stop()
    assert peak < 50e6, f"{peak / 1e6:.0f} MB to refuse 389 bytes"


def test_a_100_mb_file_is_refused_before_parsing_reading_only_the_limit(tmp_path: Path, capsys) -> None:
    path = tmp_path / "huge.yaml"
    with path.open("wb") as f:  # sparse: 100 MB long, nothing written but its first line
        f.write(b"robots: {}\n")
        f.truncate(100 * 2**20)
    tracemalloc.start()
    try:
        started = time.monotonic()
        code, out = validate(path, capsys)
        elapsed = time.monotonic() - started
        peak = tracemalloc.get_traced_memory()[1]
    finally:
        tracemalloc.stop()
    assert code == 2 and out.startswith(f"error: {path}:2:"), out
    assert f"{100 * 2**20} bytes" in out and "at most 1048576 bytes" in out
    assert elapsed < 5 and peak < 5 * source.MAX_PROBLEM_BYTES, (elapsed, peak)


def test_the_size_limit_counts_bytes_and_locates_where_it_is_crossed(tmp_path: Path, monkeypatch, capsys) -> None:
    monkeypatch.setattr(source, "MAX_PROBLEM_BYTES", 40)
    path = tmp_path / "p.yaml"
    path.write_text("robots:\n  ur3: {urdf: a.urdf}\n# a comment past the limit\n")
    code, out = validate(path, capsys)
    assert code == 2 and out.startswith(f"error: {path}:3:11: the problem file is too large"), out  # byte 40
    path.write_text("# é\n" * 9)  # 45 bytes, 36 characters: the limit is in bytes
    code, out = validate(path, capsys)
    assert code == 2 and "too large" in out, out


def test_a_file_just_under_the_limit_is_parsed(tmp_path: Path, capsys) -> None:
    """The limit refuses only what is past it: a bundled problem padded with comments to
    the limit still validates."""
    text = (PROBLEMS / "panda_box.yaml").read_text()
    padding = source.MAX_PROBLEM_BYTES - len(text.encode())
    path = tmp_path / "p.yaml"
    path.write_text(text + ("#" + "x" * 78 + "\n") * (padding // 80) + "#" * (padding % 80 - 1) + "\n")
    assert path.stat().st_size == source.MAX_PROBLEM_BYTES
    code, out = validate(path, capsys)
    assert code == 0, out


# ------------------------------------------------------------- what the fuzzer found
def _variant(tmp_path: Path, name: str, old: str, new: str) -> Path:
    text = (PROBLEMS / f"{name}.yaml").read_text()
    assert old in text
    path = tmp_path / "p.yaml"
    path.write_text(text.replace(old, new, 1))
    return path


FUZZER_FOUND = {
    # name: (problem, old, new, fragments); each passed `manip validate` before
    "infinite box": ("panda_box", "size: [0.05, 0.05, 0.05]", "size: [.inf, 0.05, 0.05]",
                     ["objects.box.shape.size[0]", "finite number"]),
    "infinite mass": ("panda_box", "mass: 0.1", "mass: .inf", ["objects.box.mass", "finite number"]),
    "nan vertex": ("panda_box", "bottom: {polygon: [[-0.025,", "bottom: {polygon: [[.nan,",
                   ["contact_surfaces.bottom.polygon[0][0]", "finite number"]),
    "nan joint limit": ("ur3_box_table", "init:\n", "init:\n", []),  # placeholder replaced below
    "marker id past its dictionary": ("panda_box", "id: 7,", "id: 50,", ["marker id 50 is not in DICT_4X4_50", "0 to 49"]),
    "huge camera image": ("panda_box", "resolution: [640, 480]", "resolution: [100000, 480]",
                          ["cameras.", "resolution[0]", "8192"]),
    "short xyz": ("ur3_box_table", "goal:\n  objects: {box: {xyz: [0.3, 0.1, 0.02]}}", "goal:\n  objects: {box: {xyz: [0.3, 0.1]}}",
                  ["goal.objects.box.xyz: too few values"]),
    "clockwise polygon on a box": ("panda_box", "bottom: {polygon: [[-0.025, -0.025, -0.025], [-0.025, 0.025, -0.025], [0.025, 0.025, -0.025], [0.025, -0.025, -0.025]]}",
                                   "bottom: {polygon: [[0.025, -0.025, -0.025], [0.025, 0.025, -0.025], [-0.025, 0.025, -0.025], [-0.025, -0.025, -0.025]]}",
                                   ["contact surface 'box/bottom'", "points into the box", "reverse the list"]),
    "value of no member of a union": ("ur3_box_table", "ur3: [0.5235987755982988, -1.5707963267948966, 1.5707963267948966, 0, 0, 0]",
                                      "ur3: 5", ["init.robots.ur3: Input should be a valid list or a valid dictionary or a valid string"]),
    "shape tag in the key": ("panda_box", "size: [0.05, 0.05, 0.05]", "size: [0.05, 0.05, -0.05]",
                             ["objects.box.shape.size[2]", "greater than 0"]),
}
FUZZER_FOUND["nan joint limit"] = ("panda_box", "    srdf: package://example-robot-data/robots/panda_description/srdf/panda.srdf\n",
                                   "    srdf: package://example-robot-data/robots/panda_description/srdf/panda.srdf\n"
                                   "    joint_limits: {panda_joint1: [.nan, 1]}\n", ["joint_limits.panda_joint1[0]", "finite number"])


@pytest.mark.parametrize("case", sorted(FUZZER_FOUND))
def test_what_the_fuzzer_found_is_refused_at_its_position(case: str, tmp_path: Path, capsys) -> None:
    name, old, new, fragments = FUZZER_FOUND[case]
    path = _variant(tmp_path, name, old, new)
    code, out = validate(path, capsys)
    assert code == 2, out
    line = next(i + 1 for i, text in enumerate(path.read_text().splitlines()) if new.strip().splitlines()[-1] in text)
    assert out.startswith(f"error: {path}:{line}:"), out
    for fragment in fragments:
        assert fragment in out, out


def test_an_error_inside_a_union_member_hides_the_other_members(tmp_path: Path, capsys) -> None:
    path = _variant(tmp_path, "panda_box", "hold: {joints:", "hold: {jints:")
    code, out = validate(path, capsys)
    assert code == 2 and "unknown key 'jints'" in out and "Did you mean 'joints'?" in out, out
    assert "'weld'" not in out and len(out.strip().splitlines()) == 2, out


def test_a_key_with_a_line_separator_is_shown_escaped_on_one_line(tmp_path: Path, capsys) -> None:
    path = _variant(tmp_path, "panda_box", "name: panda_box", 'name: panda_box\n"a\\u2028b": 1')
    code, out = validate(path, capsys)
    assert code == 2 and "unknown key 'a\\u2028b'" in out, out
    assert len(out.strip().split("\n")) == 1 and "\u2028" not in out, out


def test_a_huge_quaternion_is_normalised_not_zeroed(tmp_path: Path, capsys) -> None:
    path = _variant(tmp_path, "panda_box", "quat: [0, 0.7071067811865476, 0, 0.7071067811865476]", "quat: [0, 1e300, 0, 1e300]")
    pose = load_problem(path).problem.objects["box"].handles["top"].pose
    assert pose is not None and all(math.isfinite(c) for c in pose.quaternion())
    assert pose.quaternion() == pytest.approx((0, math.sqrt(0.5), 0, math.sqrt(0.5)))


# ------------------------------------------------------------- model files outside their place
def _with_robot_urdf(tmp_path: Path, uri: str) -> Path:
    folder = tmp_path / "problem"
    folder.mkdir(exist_ok=True)
    text = (PROBLEMS / "ur3_box_table.yaml").read_text()
    path = folder / "p.yaml"
    path.write_text(text.replace(UR3_URDF, uri, 1))
    return path


@pytest.mark.parametrize("uri, fragment", [
    ("package://example-robot-data/../../../../../../etc/passwd", "must stay inside its package"),
    ("package://../share/example-robot-data/robots/ur_description/urdf/ur3_gripper.urdf", "no package '..'"),
    ("../outside/r.urdf", "outside"),
    ("/etc/passwd", "outside"),
])
def test_a_model_file_outside_the_problem_folder_or_its_package_is_refused(uri: str, fragment: str, tmp_path: Path, capsys) -> None:
    (tmp_path / "outside").mkdir()
    (tmp_path / "outside" / "r.urdf").write_text(resolve_uri(UR3_URDF, tmp_path).read_text())
    path = _with_robot_urdf(tmp_path, uri)
    code, out = validate(path, capsys)
    assert code == 2, out
    assert out.startswith(f"error: {path}:5:"), out
    assert uri in out and fragment in out, out
    if "outside" in uri or uri.startswith("/"):
        assert "Copy the file next to the problem file" in out


def test_a_mesh_shape_outside_the_problem_folder_is_refused(tmp_path: Path, capsys) -> None:
    (tmp_path / "outside.stl").write_bytes(resolve_uri(
        "package://example-robot-data/robots/ur_description/meshes/ur3/collision/base.stl", tmp_path).read_bytes())
    (tmp_path / "problem").mkdir()
    path = _variant(tmp_path / "problem", "panda_box", "shape: {type: box, size: [0.05, 0.05, 0.05]}",
                    "shape: {type: mesh, file: ../outside.stl}")
    code, out = validate(path, capsys)
    assert code == 2 and out.startswith(f"error: {path}:21:") and "'../outside.stl' resolves to" in out, out
    assert "Copy the file next to the problem file" in out


@pytest.mark.parametrize("mesh", ["../../outside/base.stl", "/etc/hostname",
                                  "package://example-robot-data/../../../base.stl"])
def test_a_urdf_whose_mesh_escapes_is_refused(mesh: str, tmp_path: Path, capsys) -> None:
    original = resolve_uri(UR3_URDF, tmp_path).read_text()
    first_mesh = original.split('<mesh filename="', 2)[1].split('"', 1)[0]
    path = _with_robot_urdf(tmp_path, "robot/ur3.urdf")
    (path.parent / "robot").mkdir()
    (path.parent / "robot" / "ur3.urdf").write_text(original.replace(first_mesh, mesh))
    code, out = validate(path, capsys)
    assert code == 2, out
    assert out.startswith(f"error: {path}:5:") and "in URDF 'ur3.urdf'" in out and f"mesh '{mesh}'" in out, out


def test_a_urdf_entity_bomb_is_refused(tmp_path: Path, capsys) -> None:
    entities = "".join(f'<!ENTITY {c} "' + f"&{p};" * 10 + '">' for c, p in zip("bcdefghij", "abcdefghi"))
    path = _with_robot_urdf(tmp_path, "r.urdf")
    (path.parent / "r.urdf").write_text(f'<?xml version="1.0"?><!DOCTYPE r [<!ENTITY a "lol">{entities}]>'
                                        '<robot name="r"><link name="l">&j;</link></robot>')
    started = time.monotonic()
    code, out = validate(path, capsys)
    assert code == 2 and out.startswith(f"error: {path}:5:") and "cannot parse URDF" in out, out
    assert time.monotonic() - started < 5


def test_a_urdf_in_the_problem_folder_with_meshes_beside_it_is_accepted(tmp_path: Path, capsys) -> None:
    """The refusal does not catch what is allowed: a robot copied into the problem's folder
    whose meshes stay package:// URIs validates."""
    path = _with_robot_urdf(tmp_path, "robot/ur3.urdf")
    (path.parent / "robot").mkdir()
    (path.parent / "robot" / "ur3.urdf").write_text(resolve_uri(UR3_URDF, tmp_path).read_text())
    code, out = validate(path, capsys)
    assert code == 0, out


# ------------------------------------------------------------- plan files edited by hand
def _edit(d: dict, name: str) -> None:
    seg = d["segments"]
    if name == "short configuration":
        seg[2]["waypoints"][3].pop()
    elif name == "long configuration":
        seg[2]["waypoints"][0].append(0.0)
    elif name == "nan value":
        seg[1]["waypoints"][0][2] = math.nan
    elif name == "infinite time":
        seg[1]["times"][2] = math.inf
    elif name == "unknown transition":
        seg[3]["transition"] = "panda/hand > box/top | f_99"
    elif name == "state not the transition's":
        seg[3]["to_state"] = "free"
    elif name == "times decreasing":
        seg[4]["times"][5] = seg[4]["times"][3]
    elif name == "times not from 0":
        seg[0]["times"][0] = -1.0
    elif name == "times of another length":
        seg[0]["times"].pop()
    elif name.startswith("joint outside its limits"):
        seg[0]["waypoints"][5][0] = 100.0
    elif name == "zero quaternion":
        seg[0]["waypoints"][5][-4:] = [0.0, 0.0, 0.0, 0.0]
    elif name == "layout renamed":
        d["layout"][3] = "panda/joint_x"
    elif name == "no segment":
        d["segments"] = []


PLAN_EDITS = {
    "short configuration": "segment 2 ('panda/hand > box/top | f_23'), waypoints[3]: 13 values, and the layout has 14",
    "long configuration": "segment 2 ('panda/hand > box/top | f_23'), waypoints[0]: 15 values",
    "nan value": "segment 1 ('panda/hand > box/top | f_12'), waypoints[0][2]: Input should be a finite number",
    "infinite time": "segment 1 ('panda/hand > box/top | f_12'), times[2]: Input should be a finite number",
    "unknown transition": "segment 3: transition 'panda/hand > box/top | f_99' is not in the problem's constraint graph",
    "state not the transition's": "segment 3 ('panda/hand > box/top | f_34'): to_state is 'free'",
    "times decreasing": "segment 4 ('panda/hand < box/top | 0-0_43'): times[5]",
    "times not from 0": "segment 0 ('panda/hand > box/top | f_01'): times[0] is -1.0",
    "times of another length": "'times' has 47 values for 48 waypoints",
    "joint outside its limits (execute)": "segment 0 ('panda/hand > box/top | f_01'), waypoints[5]: panda/panda_joint1 = 100.0 is outside its limits",
    "zero quaternion": "segment 0 ('panda/hand > box/top | f_01'), waypoints[5]: box/qx, box/qy, box/qz, box/qw have norm 0",
    "layout renamed": "layout[3] is 'panda/joint_x' in the plan and 'panda/panda_joint4' in the problem",
    "no segment": "the plan has no segment",
}


# check-plan reports a joint past its limits as an invalid plan (exit 1), below
PLAN_CASES = [(e, c) for e in sorted(PLAN_EDITS) for c in ("check-plan", "execute") if c == "execute" or "(execute)" not in e]


@pytest.mark.parametrize("edit, command", PLAN_CASES)
def test_a_plan_edited_by_hand_is_refused_naming_the_segment_and_field(edit: str, command: str, panda_box_plan: Path,
                                                                      tmp_path: Path, capsys) -> None:
    d = json.loads(panda_box_plan.read_text())
    d["problem"] = str(PROBLEMS / "panda_box.yaml")
    _edit(d, edit)
    plan = tmp_path / "plan.json"
    plan.write_text(json.dumps(d))
    code, out = run_cli([command, str(plan)] + (["--quiet"] if command == "execute" else []), capsys)
    assert code == 2, out
    assert out.startswith(f"error: {plan}: ") and PLAN_EDITS[edit] in out, out
    assert "internal error" not in out and "Traceback" not in out


def test_check_plan_finds_a_joint_outside_its_limits(panda_box_plan: Path, tmp_path: Path, capsys) -> None:
    """A plan whose waypoint leaves the joint limits is a valid file of an invalid plan:
    check-plan reports it (exit 1) at the waypoint; execute refuses it (exit 2, above)."""
    d = json.loads(panda_box_plan.read_text())
    d["problem"] = str(PROBLEMS / "panda_box.yaml")
    _edit(d, "joint outside its limits")
    plan = tmp_path / "plan.json"
    plan.write_text(json.dumps(d))
    code, out = run_cli(["check-plan", str(plan)], capsys)
    assert code == 1, out
    assert "segment 0 ('panda/hand > box/top | f_01') at waypoint 5.000: panda/panda_joint1 = 100.0 is outside its limits" in out, out


def test_a_plan_of_a_changed_problem_is_refused_by_execute(panda_box_plan: Path, tmp_path: Path, capsys) -> None:
    problem = tmp_path / "panda_box.yaml"
    problem.write_text((PROBLEMS / "panda_box.yaml").read_text() + "# edited\n")
    code, out = run_cli(["execute", str(panda_box_plan), "--problem", str(problem), "--quiet"], capsys)
    assert code == 2 and "SHA-256" in out and "Re-plan" in out, out


def test_a_plan_nested_thousands_deep_is_refused(tmp_path: Path, capsys) -> None:
    plan = tmp_path / "plan.json"
    plan.write_text("[" * 100_000 + "]" * 100_000)
    code, out = run_cli(["check-plan", str(plan)], capsys)
    assert code == 2 and "nests thousands of levels deep" in out, out

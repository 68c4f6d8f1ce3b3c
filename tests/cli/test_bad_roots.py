"""Bad floating roots and balance: a located message naming the fix, exit code 2, no
traceback (``manip validate`` builds the scene)."""

from __future__ import annotations

import pytest

from manipulation.cli import main

ROOTS = {
    # name: (problem, (old, new), fragments of the message, text of the line it points to)
    "root_bounds on a fixed root": (
        "talos_box", ("    root_joint: freeflyer\n", "    root_joint: fixed\n"), ["fixed root", "root_bounds"], "root_bounds:"),
    "root pose for a fixed robot": (
        "pr2_boxes", ("    root_joint: planar  #", "    root_joint: fixed  #"), ["fixed root", "init.roots"], "roots: {pr2"),
    "root pose missing": (
        "pr2_boxes", ("  roots: {pr2: {xyz: [0, 0, 0]}}\n", ""), ["init.roots gives no pose", "pr2"], "init:\n"),
    "planar root pose off its plane": (
        "pr2_boxes", ("roots: {pr2: {xyz: [0, 0, 0]}}", "roots: {pr2: {xyz: [0, 0, 0.3]}}"), ["leaves that plane"], "roots: {pr2"),
    "root outside its bounds": (
        "pr2_boxes", ("roots: {pr2: {xyz: [0, 0, 0]}}", "roots: {pr2: {xyz: [1.5, 0, 0]}}"), ["outside its bounds", "root_bounds"], "roots: {pr2"),
    "foot that does not exist": (
        "talos_box", ("feet: [left_sole_link, right_sole_link]", "feet: [left_sole_lnk, right_sole_link]"),
        ["no link 'left_sole_lnk'", "Did you mean 'left_sole_link'?"], "balance:"),
    "feet off the floor": (
        "talos_box", ("roots: {talos: {xyz: [0, 0, 1.019272]}}", "roots: {talos: {xyz: [0, 0, 1.1]}}"),
        ["does not rest on a contact surface", "floor/top"], "balance:"),
    "centre of mass outside the support polygon": (
        "talos_box", ("com: relative}", "com: support_polygon, margin: 0.2}"), ["outside its feet's support polygon"], "balance:"),
}


@pytest.mark.parametrize("case", ROOTS)
def test_bad_root_or_balance_is_located(case: str, problem_variant, capsys) -> None:
    name, edit, fragments, line_text = ROOTS[case]
    # a fixed PR2 keeps no root_bounds (that is the first case), so that its init.roots is what is wrong
    extra = [("    root_bounds: {x: [-1.0, 1.0], y: [-1.0, 3.0]}\n", "")] if case == "root pose for a fixed robot" else []
    path = problem_variant(name, edit, *extra)
    code = main(["validate", str(path)])
    out = capsys.readouterr()
    message = out.out + out.err
    assert code == 2, message
    assert "Traceback" not in message
    for f in fragments:
        assert f in message, message
    # a mapping is located at its first key: the line after 'init:'
    lines = path.read_text().splitlines(keepends=True)
    line = next(i + 1 for i, text in enumerate(lines) if line_text in text) + (line_text == "init:\n")
    assert f"{path}:{line}:" in message, message

"""HPP's SRDF tags read from the bundled model packages, and malformed tags."""

from __future__ import annotations

import importlib.metadata as md
from pathlib import Path

import numpy as np
import pinocchio as pin
import pytest

from manipulation.errors import ProblemError
from manipulation.spec.srdf import Srdf, SrdfPose, parse_srdf

SHARE = Path(md.distribution("example-robot-data").locate_file("cmeel.prefix/share")).resolve()
ERD = SHARE / "example-robot-data/robots"
HPP_ENV = SHARE / "hpp_environments/srdf"
H = 0.7071067811865476


def rotation(quat_xyzw) -> np.ndarray:
    x, y, z, w = quat_xyzw
    return pin.Quaternion(w, x, y, z).matrix()


def test_ur3_gripper_position_is_read_scalar_first() -> None:
    srdf = parse_srdf(ERD / "ur_description/srdf/ur3_gripper.srdf")
    (g,) = srdf.grippers
    assert (g.name, g.link, g.clearance) == ("gripper", "tool0", 0.03)
    assert g.pose.xyz == (0.0, 0.0, 0.055)
    assert g.pose.quat == (-0.5, -0.5, -0.5, 0.5)  # written "0.5 -0.5 -0.5 -0.5" (qw qx qy qz)
    R = rotation(g.pose.quat)
    np.testing.assert_allclose(R[:, 0], [0, 0, 1], atol=1e-12)  # approach along the flange's z
    np.testing.assert_allclose(R[:, 1], [1, 0, 0], atol=1e-12)  # fingers close along tool0's x
    assert srdf.handles == () and srdf.contacts == ()


def test_sphere_handles() -> None:
    srdf = parse_srdf(HPP_ENV / "construction_set/sphere.srdf")
    handles = {h.name: h for h in srdf.handles}
    assert set(handles) == {"handle", "magnet"}
    handle, magnet = handles["handle"], handles["magnet"]
    assert (handle.link, handle.clearance, handle.mask) == ("base_link", 0.025, (True,) * 6)
    assert handle.pose.quat == (0.0, H, 0.0, H)
    np.testing.assert_allclose(rotation(handle.pose.quat)[:, 0], [0, 0, -1], atol=1e-12)  # grasped from above
    assert magnet.pose.quat == (0.0, 0.0, 0.0, 1.0)
    assert magnet.mask == (True, True, True, False, False, False)


def test_hpp_environments_box_contacts_and_handles() -> None:
    srdf = parse_srdf(HPP_ENV / "ur_benchmark/box.srdf")
    (contact,) = srdf.contacts
    assert (contact.name, contact.link) == ("box_surface", "base_link")
    # <shape> 4 0 2 3 1 4 4 5 7 6: two quadrilaterals, the faces x = -0.015 and x = +0.015
    assert len(contact.polygons) == 2
    assert contact.polygons[0] == ((-0.015, -0.025, -0.025), (-0.015, -0.025, 0.025), (-0.015, 0.025, 0.025), (-0.015, 0.025, -0.025))
    assert all(p[0] == 0.015 for p in contact.polygons[1]) and len(contact.polygons[1]) == 4
    handle2 = {h.name: h for h in srdf.handles}["handle2"]
    assert handle2.pose.quat == (0.0, H, H, 0.0)  # written "0 0 H H" on a second line: qw = 0


def test_ground_srdf_has_no_tags() -> None:
    assert parse_srdf(HPP_ENV / "construction_set/ground.srdf") == Srdf()


def test_panda_group_state() -> None:
    default = parse_srdf(ERD / "panda_description/srdf/panda.srdf").group_states["default"]
    assert default["panda_joint4"] == -2.35619 and default["panda_finger_joint1"] == 0.001
    assert len(default) == 8


def write(tmp_path: Path, body: str) -> Path:
    path = tmp_path / "model.srdf"
    path.write_text(f'<?xml version="1.0"?>\n<robot name="r">\n{body}\n</robot>\n')
    return path


def test_attribute_positions(tmp_path: Path) -> None:
    srdf = parse_srdf(write(tmp_path, """
      <gripper name="a"><position xyz="0 0 0.1" rpy="0 0 1.5707963267948966"/><link name="l"/></gripper>
      <gripper name="b"><position xyz="1 2 3" wxyz="0 1 0 0"/><link name="l"/></gripper>
      <gripper name="c"><position>0.1 0.2 0.3</position><link name="l"/></gripper>"""))
    a, b, c = srdf.grippers
    np.testing.assert_allclose(a.pose.quat, [0, 0, np.sin(np.pi / 4), np.cos(np.pi / 4)], atol=1e-12)
    assert b.pose == SrdfPose((1.0, 2.0, 3.0), (1.0, 0.0, 0.0, 0.0))
    assert c.pose.quat == (0.0, 0.0, 0.0, 1.0) and c.pose.xyz == (0.1, 0.2, 0.3)


@pytest.mark.parametrize("body, message", [
    ("<gripper name='g'><position>0 0 0 1 0</position><link name='l'/></gripper>", "needs 7 numbers"),
    ("<gripper name='g'><position>0 0 a 1 0 0 0</position><link name='l'/></gripper>", "expected numbers"),
    ("<gripper name='g'><position>0 0 0 1 0 0 0</position></gripper>", "has no <link"),
    ("<handle name='h'><mask>true true true</mask><link name='l'/></handle>", "needs 6 booleans"),
    ("<contact name='c'><link name='l'/><point>0 0 0 1 0</point><shape>1 0</shape></contact>", "multiple of 3"),
    ("<gripper name='g'>", "not valid XML"),
    # hand-written values that once escaped as ValueError, IndexError or a pydantic error
    ("<gripper name='g' clearance='wide'><link name='l'/></gripper>", "clearance: expected numbers"),
    ("<handle name='h' clearance='nan'><link name='l'/></handle>", "each must be finite"),
    ("<handle name='h'><position xyz='0 0' rpy='0 0 0'/><link name='l'/></handle>", "xyz: expected 3 numbers"),
    ("<handle name='h'><position wxyz='1 0 0'/><link name='l'/></handle>", "wxyz: expected 4 numbers"),
    ("<handle name='h'><position wxyz='0 0 0 0'/><link name='l'/></handle>", "zero quaternion"),
    ("<handle name='h'><position>0 0 0 0 0 0 0</position><link name='l'/></handle>", "zero quaternion"),
    ("<contact name='c'><link name='l'/><point>0 0 0 1 0 0 0 1 0</point><shape>3 0 1 5</shape></contact>", "indices of <point>"),
    ("<contact name='c'><link name='l'/><point>0 0 0 1 0 0 0 1 0</point><shape>4 0 1 2</shape></contact>", "indices of <point>"),
    ("<contact name='c'><link name='l'/><point>0 0 0 1 0 0 0 1 0</point><shape>3 0 1 -1</shape></contact>", "indices of <point>"),
    ("<contact name='c'><link name='l'/><point>0 0 0 1 0 0 0 1 0</point><shape>1e400 0</shape></contact>", "each must be finite"),
    ("<group_state name='home' group='arm'><joint name='j' value='up'/></group_state>", "joint 'j': expected numbers"),
    ("<group_state name='home' group='arm'><joint name='j' value=''/></group_state>", "the value is empty"),
])
def test_malformed_tags_are_located_errors(tmp_path: Path, body: str, message: str) -> None:
    path = write(tmp_path, body)
    with pytest.raises(ProblemError, match=message) as e:
        parse_srdf(path)
    assert str(path) in str(e.value)

"""The composite scene of the bundled problems against pinocchio's own reading of the
same URDF files: configuration layout, gripper, handle, surface, marker and camera frames,
locked joints and joint-limit overrides."""

from __future__ import annotations

import xml.etree.ElementTree as ET

import numpy as np
import pinocchio as pin
import pytest

from manipulation.scene import Scene, build_scene
from manipulation.spec import parse_problem

from .conftest import PROBLEMS, SHARE, bundled_scene

ROBOTS = SHARE / "example-robot-data/robots"
UR3_URDF = ROBOTS / "ur_description/urdf/ur3_gripper.urdf"
UR3_SRDF = ROBOTS / "ur_description/srdf/ur3_gripper.srdf"
PANDA_URDF = ROBOTS / "panda_description/urdf/panda.urdf"
UR3_JOINTS = ("shoulder_pan_joint", "shoulder_lift_joint", "elbow_joint", "wrist_1_joint", "wrist_2_joint", "wrist_3_joint")


def srdf_gripper_pose(path, name: str) -> pin.SE3:
    """A ``<gripper>`` position read directly, as HPP writes it: x y z qw qx qy qz."""
    el = ET.parse(path).getroot().find(f"gripper[@name='{name}']")
    x, y, z, qw, qx, qy, qz = (float(t) for t in el.findtext("position").split())
    return pin.SE3(pin.Quaternion(qw, qx, qy, qz).matrix(), np.array([x, y, z]))


def frame_placements(scene: Scene, q: np.ndarray) -> pin.Data:
    data = scene.model.createData()
    pin.framesForwardKinematics(scene.model, data, q)
    return data


def joint_values(scene: Scene, q: np.ndarray, robot: str, reference: pin.Model, fixed: dict[str, float] | None = None) -> np.ndarray:
    """The configuration of the stand-alone ``reference`` model matching ``q``, joint by joint, by name."""
    fixed = fixed or {}
    q_ref = pin.neutral(reference)
    by_name = {e.name: e for e in scene.layout}
    for jid in range(1, reference.njoints):
        name = reference.names[jid]
        idx = reference.joints[jid].idx_q
        q_ref[idx] = fixed[name] if name in fixed else q[by_name[f"{robot}/{name}"].idx_q]
    return q_ref


def random_configurations(scene: Scene, n: int, seed: int = 0) -> list[np.ndarray]:
    np.random.seed(seed)  # pinocchio draws from numpy's global generator
    return [pin.randomConfiguration(scene.model) for _ in range(n)]


def assert_same_pose(a: pin.SE3, b: pin.SE3, tol: float = 1e-9) -> None:
    np.testing.assert_allclose(a.homogeneous, b.homogeneous, atol=tol)


def variant(name: str, *replacements: str) -> Scene:
    """The scene of a bundled problem with passages of its text replaced: old, new, old, new..."""
    path = PROBLEMS / f"{name}.yaml"
    text = path.read_text()
    for old, new in zip(replacements[::2], replacements[1::2], strict=True):
        assert text.count(old) == 1, f"{old!r} is not once in {path.name}"
        text = text.replace(old, new)
    return build_scene(parse_problem(text, path))


# ------------------------------------------------------------------ layout
def test_layout_is_contiguous_robots_first_then_free_flyers(any_scene: Scene) -> None:
    scene = any_scene
    idx_q = idx_v = 0
    for e in scene.layout:
        assert (e.idx_q, e.idx_v) == (idx_q, idx_v), e
        idx_q, idx_v = idx_q + e.nq, idx_v + e.nv
    assert (idx_q, idx_v) == (scene.nq, scene.nv)
    kinds = [e.kind for e in scene.layout]
    assert kinds == sorted(kinds, key=lambda k: k == "object"), "objects come after every robot joint"
    assert [e.name for e in scene.layout if e.kind == "object"] == list(scene.problem.objects)
    assert all((e.nq, e.nv) == (7, 6) for e in scene.layout if e.kind == "object")
    assert len(scene.variable_names()) == scene.nq
    assert scene.robot_slice() == slice(0, sum(e.nq for e in scene.layout if e.kind == "joint"))


def test_dual_arm_layout_names_and_slices(dual: Scene) -> None:
    assert dual.robots == {r: tuple(f"{r}/{j}" for j in UR3_JOINTS) for r in ("left", "right")}
    assert [(e.name, e.idx_q, e.nq) for e in dual.layout][-2:] == [("right/wrist_3_joint", 11, 1), ("bar", 12, 7)]
    assert dual.variable_names()[12:] == ["bar/x", "bar/y", "bar/z", "bar/qx", "bar/qy", "bar/qz", "bar/qw"]
    assert dual.objects["bar"].idx_q == 12 and dual.objects["bar"].idx_v == 12


def test_object_slice_is_xyz_then_quaternion_xyzw(spheres: Scene) -> None:
    obj = spheres.objects["sphere1"]
    assert obj.idx_q == 13
    q = spheres.q_init.copy()
    rotation = pin.utils.rpyToMatrix(0.3, -0.2, 1.1)
    qx, qy, qz, qw = pin.Quaternion(rotation).coeffs()
    q[13:20] = [0.1, -0.2, 0.3, qx, qy, qz, qw]
    M = frame_placements(spheres, q).oMf[obj.frame_id]
    np.testing.assert_allclose(M.translation, [0.1, -0.2, 0.3], atol=1e-12)
    np.testing.assert_allclose(M.rotation, rotation, atol=1e-12)
    np.testing.assert_allclose(spheres.q_init[13:20], [0.3, 0, 0.02, 0, 0, 0, 1])


def test_goal_pose_given_in_rpy_becomes_a_quaternion(panda: Scene) -> None:
    box = panda.objects["box"]
    np.testing.assert_allclose(panda.q_goal[box.idx_q:box.idx_q + 7], [0.45, 0.25, 0.025, 0, 0, np.sin(0.25), np.cos(0.25)], atol=1e-12)


def test_init_from_an_srdf_group_state(panda: Scene) -> None:
    # panda.srdf, group state 'default'
    np.testing.assert_allclose(panda.q_init[:7], [0, -0.785398, 0, -2.35619, 0, 1.5707, 0.785398])


def test_geometry_owners_follow_the_names(any_scene: Scene) -> None:
    for g, owner in zip(any_scene.geom.geometryObjects, any_scene.geometry_owner, strict=True):
        assert g.name.split("/")[0] == owner
        assert owner in any_scene.owner_kind


def test_second_robot_owns_its_geometries(dual: Scene) -> None:
    owned = {r: [g.name for g, o in zip(dual.geom.geometryObjects, dual.geometry_owner) if o == r] for r in ("left", "right")}
    assert len(owned["left"]) == len(owned["right"]) == 11
    assert all(n.startswith("right/") for n in owned["right"])


# ------------------------------------------------------------------ grippers
UR3_BASES = {
    "ur3": pin.SE3.Identity(),
    "left": pin.SE3.Identity(),
    "right": pin.SE3(pin.utils.rpyToMatrix(0, 0, np.pi), np.array([0.8, 0, 0])),
}


@pytest.mark.parametrize("problem, gripper", [
    ("ur3_box_table", "ur3/gripper"), ("ur3_spheres", "ur3/gripper"),
    ("dual_arm_handover", "left/gripper"), ("dual_arm_handover", "right/gripper"),
])
def test_ur3_gripper_frame_matches_pinocchio_forward_kinematics(problem: str, gripper: str) -> None:
    scene = bundled_scene(problem)
    robot = gripper.split("/")[0]
    reference = pin.buildModelFromUrdf(str(UR3_URDF))
    rdata = reference.createData()
    tool0 = reference.getFrameId("tool0")
    in_tool0 = srdf_gripper_pose(UR3_SRDF, "gripper")
    for q in random_configurations(scene, 5):
        pin.framesForwardKinematics(reference, rdata, joint_values(scene, q, robot, reference))
        expected = UR3_BASES[robot] * rdata.oMf[tool0] * in_tool0
        assert_same_pose(frame_placements(scene, q).oMf[scene.grippers[gripper].frame_id], expected)


def test_ur3_gripper_approaches_along_the_flange_axis(ur3: Scene) -> None:
    data = frame_placements(ur3, ur3.q_init)
    tool0 = data.oMf[ur3.model.getFrameId("ur3/tool0")]
    gripper = data.oMf[ur3.grippers["ur3/gripper"].frame_id]
    np.testing.assert_allclose(gripper.rotation[:, 0], tool0.rotation[:, 2], atol=1e-9)
    np.testing.assert_allclose(tool0.actInv(gripper).translation, [0, 0, 0.055], atol=1e-12)


def test_panda_hand_frame_is_the_tcp_of_the_urdf_fingers_open(panda: Scene) -> None:
    reference = pin.buildModelFromUrdf(str(PANDA_URDF))
    rdata = reference.createData()
    hand, tcp = reference.getFrameId("panda_hand"), reference.getFrameId("panda_hand_tcp")
    fingers = {"panda_finger_joint1": 0.04, "panda_finger_joint2": 0.04}
    for q in random_configurations(panda, 5):
        pin.framesForwardKinematics(reference, rdata, joint_values(panda, q, "panda", reference, fingers))
        M = frame_placements(panda, q).oMf[panda.grippers["panda/hand"].frame_id]
        np.testing.assert_allclose(M.translation, rdata.oMf[tcp].translation, atol=1e-9)
        np.testing.assert_allclose(M.rotation[:, 0], rdata.oMf[hand].rotation[:, 2], atol=1e-9)  # approach
        np.testing.assert_allclose(M.rotation[:, 1], rdata.oMf[hand].rotation[:, 1], atol=1e-9)  # closing


def test_finger_joints_are_locked_open(panda: Scene) -> None:
    fingers = ("panda/panda_finger_joint1", "panda/panda_finger_joint2")
    assert panda.locked == dict.fromkeys(fingers, 0.04)
    assert not any(panda.model.existJointName(j) for j in fingers)
    assert panda.robots["panda"] == tuple(f"panda/panda_joint{i}" for i in range(1, 8))
    assert panda.nq == 7 + 7
    hold = panda.grippers["panda/hand"].hold
    assert hold.joints == fingers and hold.open == (0.04, 0.04)
    # the fingers' collision geometry sits where the open fingers are
    reference = pin.buildModelFromUrdf(str(PANDA_URDF))
    rgeom = pin.buildGeomFromUrdf(reference, str(PANDA_URDF), pin.COLLISION, package_dirs=[str(SHARE)])
    rdata, rgdata = reference.createData(), pin.GeometryData(rgeom)
    q = random_configurations(panda, 1, seed=3)[0]
    pin.updateGeometryPlacements(reference, rdata, rgeom, rgdata, joint_values(panda, q, "panda", reference, {f.split("/")[1]: 0.04 for f in fingers}))
    data, gdata = panda.model.createData(), pin.GeometryData(panda.geom)
    pin.updateGeometryPlacements(panda.model, data, panda.geom, gdata, q)
    for name in ("panda_leftfinger_0", "panda_rightfinger_3"):
        assert_same_pose(gdata.oMg[panda.geom.getGeometryId(f"panda/{name}")], rgdata.oMg[rgeom.getGeometryId(name)])


def test_locked_joint_is_removed_and_held_at_its_value() -> None:
    scene = variant("ur3_box_table", "    joint_limits:\n", "    locked_joints: {wrist_3_joint: 0.3}\n    joint_limits:\n",
                    "1.5707963267948966, 0, 0, 0]}", "1.5707963267948966, 0, 0]}")  # init without the locked joint
    assert scene.locked == {"ur3/wrist_3_joint": 0.3}
    assert scene.robots["ur3"] == tuple(f"ur3/{j}" for j in UR3_JOINTS[:5])
    assert scene.nq == 5 + 7 and scene.objects["box"].idx_q == 5
    reference = pin.buildModelFromUrdf(str(UR3_URDF))
    rdata = reference.createData()
    q = random_configurations(scene, 1)[0]
    pin.framesForwardKinematics(reference, rdata, joint_values(scene, q, "ur3", reference, {"wrist_3_joint": 0.3}))
    expected = rdata.oMf[reference.getFrameId("tool0")] * srdf_gripper_pose(UR3_SRDF, "gripper")
    assert_same_pose(frame_placements(scene, q).oMf[scene.grippers["ur3/gripper"].frame_id], expected)


# ------------------------------------------------------------------ limits
def test_joint_limit_overrides_are_applied(ur3: Scene) -> None:
    reference = pin.buildModelFromUrdf(str(UR3_URDF))
    expected = {"shoulder_pan_joint": (-np.pi, 4.0), "shoulder_lift_joint": (-np.pi, 0.0), "elbow_joint": (-2.6, 2.6)}
    for j in UR3_JOINTS:
        iq = ur3.model.joints[ur3.model.getJointId(f"ur3/{j}")].idx_q
        ir = reference.joints[reference.getJointId(j)].idx_q
        lo, hi = expected.get(j, (reference.lowerPositionLimit[ir], reference.upperPositionLimit[ir]))
        assert (ur3.model.lowerPositionLimit[iq], ur3.model.upperPositionLimit[iq]) == (lo, hi), j


def test_velocity_limit_override_is_applied() -> None:
    scene = variant("ur3_box_table", "    joint_limits:\n", "    velocity_limits: {elbow_joint: 1.5}\n    joint_limits:\n")
    reference = pin.buildModelFromUrdf(str(UR3_URDF))
    for j in UR3_JOINTS:
        iv = scene.model.joints[scene.model.getJointId(f"ur3/{j}")].idx_v
        urdf = reference.velocityLimit[reference.joints[reference.getJointId(j)].idx_v]
        assert scene.model.velocityLimit[iv] == (1.5 if j == "elbow_joint" else urdf), j


def test_object_translation_bounds_are_the_workspace(spheres: Scene) -> None:
    for obj in spheres.objects.values():
        i = obj.idx_q
        np.testing.assert_array_equal(spheres.model.lowerPositionLimit[i:i + 3], [-1, -1, -0.1])
        np.testing.assert_array_equal(spheres.model.upperPositionLimit[i:i + 3], [1, 1, 1])
        assert np.all(np.abs(spheres.model.upperPositionLimit[i + 3:i + 7]) < 1.01)


# ------------------------------------------------------------------ handles, surfaces, markers, cameras
def test_handle_frame_is_object_pose_times_handle_pose(any_scene: Scene) -> None:
    for q in random_configurations(any_scene, 3):
        data = frame_placements(any_scene, q)
        for h in any_scene.handles.values():
            assert_same_pose(data.oMf[h.frame_id], any_scene.object_pose(q, h.object) * h.placement)


def test_every_bundled_handle_is_approached_from_above(any_scene: Scene) -> None:
    for h in any_scene.handles.values():
        np.testing.assert_allclose(h.placement.rotation[:, 0], [0, 0, -1], atol=1e-12, err_msg=h.name)


def test_handle_poses_come_from_the_yaml_or_the_srdf(dual: Scene, spheres: Scene) -> None:
    np.testing.assert_allclose(dual.handles["bar/left_end"].placement.translation, [-0.07, 0, 0])
    np.testing.assert_allclose(dual.handles["bar/right_end"].placement.translation, [0.07, 0, 0])
    sphere = spheres.handles["sphere0/handle"]  # sphere.srdf: 0 0 0, qw .707 qx 0 qy .707 qz 0
    assert_same_pose(sphere.placement, pin.SE3(pin.utils.rpyToMatrix(0, np.pi / 2, 0), np.zeros(3)))
    assert sphere.clearance == 0.025
    assert sphere.mask == (True, True, True, False, True, True)  # rotation about x free
    assert set(spheres.handles) == {"sphere0/handle", "sphere1/handle"}  # 'magnet' left out


def test_contact_surface_normals_point_out_of_objects_and_up_from_the_environment(any_scene: Scene) -> None:
    data = frame_placements(any_scene, any_scene.q_init)
    for s in any_scene.surfaces.values():
        assert np.isclose(np.linalg.norm(s.normal), 1.0)
        world = data.oMf[s.frame_id].rotation @ s.normal
        np.testing.assert_allclose(world, [0, 0, -1] if s.on_object else [0, 0, 1], atol=1e-9, err_msg=s.name)
        assert (s.joint_id != 0) == s.on_object


def test_marker_frame_is_on_the_top_face(panda: Scene) -> None:
    marker = panda.markers["box/top"]
    assert (marker.dictionary, marker.marker_id, marker.size) == ("DICT_4X4_50", 7, 0.04)
    M = frame_placements(panda, panda.q_goal).oMf[marker.frame_id]
    expected = panda.object_pose(panda.q_goal, "box") * pin.SE3(np.eye(3), np.array([0, 0, 0.025]))
    assert_same_pose(M, expected)


def test_cameras_fixed_and_on_the_hand(panda: Scene) -> None:
    scene_cam, wrist = panda.cameras["scene"], panda.cameras["wrist"]
    assert panda.model.frames[scene_cam.frame_id].parentJoint == 0
    assert panda.model.frames[wrist.frame_id].parentJoint == panda.model.getJointId("panda/panda_joint7")
    assert wrist.parent == "panda/panda_hand" and wrist.resolution == (640, 480)


def test_hpp_object_brings_its_srdf_handles_and_contacts(tmp_path) -> None:
    path = tmp_path / "hpp_box.yaml"
    path.write_text("""
robots:
  ur3:
    urdf: package://example-robot-data/robots/ur_description/urdf/ur3_gripper.urdf
    srdf: package://example-robot-data/robots/ur_description/srdf/ur3_gripper.srdf
objects:
  box:
    urdf: package://hpp_environments/urdf/ur_benchmark/box.urdf
    srdf: package://hpp_environments/srdf/ur_benchmark/box.srdf
init:
  robots: {ur3: [0, -1.57, 1.57, 0, 0, 0]}
  objects: {box: {xyz: [0.3, 0, 0.3]}}
""")
    scene = build_scene(parse_problem(path.read_text(), path))
    assert set(scene.handles) == {"box/handle", "box/handle2"}
    handle2 = scene.handles["box/handle2"]  # "0 0 0  0 0 H H": a half turn about (y + z)
    np.testing.assert_allclose(handle2.placement.rotation, [[-1, 0, 0], [0, 0, 1], [0, 1, 0]], atol=1e-12)
    # one <contact> with two quadrilaterals: the box's faces x = -0.015 and x = +0.015, pointing out
    surfaces = {n: s for n, s in scene.surfaces.items() if s.owner == "box"}
    assert set(surfaces) == {"box/box_surface", "box/box_surface.1"}
    np.testing.assert_allclose(surfaces["box/box_surface"].normal, [-1, 0, 0])
    np.testing.assert_allclose(surfaces["box/box_surface.1"].normal, [1, 0, 0])
    assert all(s.joint_id == scene.objects["box"].joint_id for s in surfaces.values())


def test_every_geometry_has_its_bounding_radius() -> None:
    scene = bundled_scene("ur3_box_table")
    radii = {go.name: go.geometry.aabb_radius for go in scene.geom.geometryObjects}
    assert all(r > 0 for r in radii.values()), radii
    assert abs(radii["box/shape"] - 0.02 * 3 ** 0.5) < 1e-9

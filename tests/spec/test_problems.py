"""The bundled problems say what their comments claim: each loads and builds, objects rest
on contact surfaces (dual_arm_carry's bar is in both grippers instead), ur3_spheres is HPP's benchmark, panda_box's box fits the hand and is
seen by the fixed camera, and the handover needs both arms."""

from __future__ import annotations

import functools
import re
from pathlib import Path

import numpy as np
import pinocchio as pin
import pytest

from manipulation.graph.checks import grasps_at
from manipulation.scene import Scene, build_scene
from manipulation.spec import load_problem

PROBLEMS = Path(__file__).resolve().parents[2] / "problems"
BUNDLED = ("construction_set", "dual_arm_carry", "dual_arm_handover", "panda_box", "pr2_boxes", "pr2_two_hand", "romeo_placard",
           "talos_box", "tiago_panel", "ur10_plate", "ur3_box_table", "ur3_spheres", "ur3_tower", "ur3_tower_unstack")
HELD_THROUGHOUT = ("dual_arm_carry", "pr2_two_hand", "romeo_placard")  # objects without contact surfaces, in the grippers at init and goal
FIXED_PARTS = ("tiago_panel", "ur10_plate")  # parts that are not movable: on a fixture, no contact surface


@functools.cache
def scene_of(name: str) -> Scene:
    return build_scene(load_problem(PROBLEMS / f"{name}.yaml"))


def placements(scene: Scene, q: np.ndarray) -> pin.Data:
    data = scene.model.createData()
    pin.framesForwardKinematics(scene.model, data, q)
    return data


def world_polygon(scene: Scene, data: pin.Data, surface: str) -> tuple[np.ndarray, np.ndarray]:
    s = scene.surfaces[surface]
    M = data.oMf[s.frame_id]
    return (M.rotation @ s.vertices.T).T + M.translation, M.rotation @ s.normal


def inside_2d(point: np.ndarray, polygon: np.ndarray) -> bool:
    """Whether ``point`` (x, y) is inside the counter-clockwise convex ``polygon`` (N, 2)."""
    edges = np.roll(polygon, -1, axis=0) - polygon
    to_point = point - polygon
    return bool(np.all(edges[:, 0] * to_point[:, 1] - edges[:, 1] * to_point[:, 0] >= 0))


def distance_to_polygon(point: np.ndarray, polygon: np.ndarray) -> float:
    """Distance from a 2-D point outside a convex polygon to it: to the nearest edge."""
    out = np.inf
    for a, b in zip(polygon, np.roll(polygon, -1, axis=0)):
        t = np.clip((point - a) @ (b - a) / ((b - a) @ (b - a)), 0.0, 1.0)
        out = min(out, float(np.linalg.norm(point - a - t * (b - a))))
    return out


def supports(scene: Scene, q: np.ndarray, obj: str) -> list[str]:
    """The surfaces of other bodies that an object's contact polygon lies flat on (0.1 mm), its centre inside."""
    data = placements(scene, q)
    out = []
    for o in (n for n, s in scene.surfaces.items() if s.owner == obj):
        vertices, normal = world_polygon(scene, data, o)
        for e in (n for n, s in scene.surfaces.items() if s.owner != obj):
            env, env_normal = world_polygon(scene, data, e)
            on_plane = np.allclose((vertices - env[0]) @ env_normal, 0.0, atol=1e-9)
            if on_plane and np.allclose(normal, -env_normal) and inside_2d(vertices.mean(axis=0)[:2], env[:, :2]):
                out.append(e)
    return out


def test_every_bundled_problem_loads_and_builds() -> None:
    assert tuple(sorted(p.stem for p in PROBLEMS.glob("*.yaml"))) == BUNDLED
    for name in BUNDLED:
        scene = scene_of(name)
        assert scene.problem.name == name
        assert scene.grippers and scene.handles and scene.objects


@pytest.mark.parametrize("name", [n for n in BUNDLED if n not in HELD_THROUGHOUT + FIXED_PARTS])
def test_objects_rest_on_a_contact_surface_in_init_and_goal(name: str) -> None:
    scene = scene_of(name)
    for q in (scene.q_init, scene.q_goal):
        held = {h.split("/", 1)[0] for _, h in grasps_at(scene, q)}
        for obj in scene.objects:
            assert obj in held or supports(scene, q, obj), f"{name}: {obj} lies on no contact surface"


# ------------------------------------------------------------------ ur3_spheres = hpp_benchmark
HPP_ARM = [np.pi / 6, -np.pi / 2, np.pi / 2, 0, 0, 0]


def test_ur3_spheres_has_hpp_benchmark_configurations() -> None:
    scene = scene_of("ur3_spheres")
    sphere = lambda x: [x, 0, 0.02, 0, 0, 0, 1]  # noqa: E731
    np.testing.assert_allclose(scene.q_init, HPP_ARM + sphere(0.2) + sphere(0.3), atol=1e-15)
    np.testing.assert_allclose(scene.q_goal, HPP_ARM + sphere(0.3) + sphere(0.2), atol=1e-15)


def test_ur3_spheres_has_hpp_benchmark_bounds() -> None:
    scene = scene_of("ur3_spheres")
    lo, hi = scene.model.lowerPositionLimit, scene.model.upperPositionLimit
    np.testing.assert_allclose(lo[:3], [-np.pi, -np.pi, -2.6])
    np.testing.assert_allclose(hi[:3], [4, 0, 2.6])
    for obj in scene.objects.values():  # setJointBounds(..., [-1, 1, -1, 1, -0.1, 1] + [-1.0001, 1.0001] * 4)
        i = obj.idx_q
        np.testing.assert_allclose(lo[i:i + 3], [-1, -1, -0.1])
        np.testing.assert_allclose(hi[i:i + 3], [1, 1, 1])


def test_ur3_spheres_handle_is_hpps_with_the_approach_rotation_free() -> None:
    scene = scene_of("ur3_spheres")
    for name in ("sphere0/handle", "sphere1/handle"):
        assert scene.handles[name].mask == (True, True, True, False, True, True)
        assert scene.handles[name].clearance == 0.025


def test_ur3_spheres_placement_fixes_z_roll_pitch_as_hpp() -> None:
    # HPP: z = 0.02, roll = pitch = 0, x y yaw free. A sphere pose satisfying that puts its
    # polygon flat on the ground's; a tilted or lifted one does not.
    scene = scene_of("ur3_spheres")
    i = scene.objects["sphere0"].idx_q
    rng = np.random.default_rng(0)
    for _ in range(5):
        q = scene.q_init.copy()
        x, y, yaw = rng.uniform([-0.9, -0.9, -np.pi], [0.9, 0.9, np.pi])
        q[i:i + 7] = [x, y, 0.02, 0, 0, np.sin(yaw / 2), np.cos(yaw / 2)]
        assert supports(scene, q, "sphere0") == ["ground/top"]
        lifted, tilted = q.copy(), q.copy()
        lifted[i + 2] = 0.03
        tilted[i + 3:i + 7] = pin.Quaternion(pin.utils.rpyToMatrix(0.1, 0, yaw)).coeffs()
        assert supports(scene, lifted, "sphere0") == supports(scene, tilted, "sphere0") == []


# ------------------------------------------------------------------ panda_box
def test_panda_box_fits_between_the_fingers() -> None:
    scene = scene_of("panda_box")
    width = scene.problem.objects["box"].shape.size[1]  # the fingers close along the box's y
    hold = scene.grippers["panda/hand"].hold
    assert 2 * min(hold.closed) < width < 2 * min(hold.open) - 0.02  # a 1 cm gap each side when open


def test_panda_box_marker_fits_on_the_top_face() -> None:
    scene = scene_of("panda_box")
    box = scene.problem.objects["box"].shape.size
    marker = scene.problem.objects["box"].markers["top"]
    assert marker.pose.xyz == (0, 0, box[2] / 2)
    assert marker.size < min(box[:2])


@pytest.mark.parametrize("which", ["q_init", "q_goal"])
def test_panda_box_scene_camera_sees_the_marker(which: str) -> None:
    scene = scene_of("panda_box")
    cam = scene.cameras["scene"]
    data = placements(scene, getattr(scene, which))
    p = data.oMf[cam.frame_id].actInv(data.oMf[scene.markers["box/top"].frame_id].translation)
    assert 0.5 < np.linalg.norm(p) < 0.8
    width, height = cam.resolution
    f = height / 2 / np.tan(cam.fovy / 2)
    u, v = f * p[0] / p[2] + width / 2, f * p[1] / p[2] + height / 2
    assert p[2] > 0 and 0 < u < width and 0 < v < height
    # the marker faces the camera
    to_camera = data.oMf[cam.frame_id].translation - data.oMf[scene.markers["box/top"].frame_id].translation
    assert to_camera @ data.oMf[scene.markers["box/top"].frame_id].rotation[:, 2] > 0


# ------------------------------------------------------------------ dual_arm_carry
def test_carry_holds_the_bar_in_both_grippers_at_init_and_goal() -> None:
    scene = scene_of("dual_arm_carry")
    both = {("left/gripper", "bar/left_end"), ("right/gripper", "bar/right_end")}
    for q in (scene.q_init, scene.q_goal):
        assert grasps_at(scene, q, tolerance=1e-6) == both
    assert not any(s.owner == "bar" for s in scene.surfaces.values())  # it can never be put down


# ------------------------------------------------------------------ dual_arm_handover
def allowed(scene: Scene, gripper: str, handle: str) -> bool:
    """HPP's rules: the first rule whose two expressions match decides; no match allows."""
    for rule in scene.problem.rules:
        if re.fullmatch(rule.gripper, gripper) and re.fullmatch(rule.handle, handle):
            return rule.allow
    return True


def test_handover_rules_give_each_gripper_its_own_end() -> None:
    scene = scene_of("dual_arm_handover")
    grasps = {(g, h) for g in scene.grippers for h in scene.handles if allowed(scene, g, h)}
    assert grasps == {("left/gripper", "bar/left_end"), ("right/gripper", "bar/right_end")}


def test_handover_tables_are_out_of_the_other_arms_reach() -> None:
    scene = scene_of("dual_arm_handover")
    data = placements(scene, scene.q_init)
    base = {r: data.oMf[scene.model.getFrameId(f"{r}/base_link")].translation[:2] for r in ("left", "right")}
    offset = max(np.linalg.norm(h.placement.translation[:2]) for h in scene.handles.values())  # handle from the bar centre
    for table, own, other in (("left_table/top", "left", "right"), ("right_table/top", "right", "left")):
        corners = world_polygon(scene, data, table)[0][:, :2]
        assert not inside_2d(base[other], corners)
        assert distance_to_polygon(base[other], corners) - offset > 0.65  # the other arm reaches ~0.58 m from above
        assert max(np.linalg.norm(c - base[own]) for c in corners) + offset < 0.55  # the farthest point is a corner


def test_panda_box_wrist_camera_sees_the_whole_marker_at_the_pregrasp() -> None:
    scene = scene_of("panda_box")
    cam, gripper, handle = scene.cameras["wrist"], scene.grippers["panda/hand"], scene.handles["box/top"]
    marker = scene.markers["box/top"]
    frames = scene.model.frames
    assert frames[cam.frame_id].parentJoint == frames[gripper.frame_id].parentJoint
    gripper_to_camera = frames[gripper.frame_id].placement.actInv(frames[cam.frame_id].placement)
    data = placements(scene, scene.q_init)
    # at the pregrasp the gripper frame is the handle frame moved back along its x axis
    pregrasp = data.oMf[handle.frame_id] * pin.SE3(np.eye(3), np.array([-(handle.clearance + gripper.clearance), 0, 0]))
    camera = pregrasp * gripper_to_camera
    width, height = cam.resolution
    f = height / 2 / np.tan(cam.fovy / 2)
    half = marker.size / 2
    for corner in ([-half, -half, 0], [half, -half, 0], [half, half, 0], [-half, half, 0]):
        p = camera.actInv(data.oMf[marker.frame_id].act(np.array(corner)))
        u, v = f * p[0] / p[2] + width / 2, f * p[1] / p[2] + height / 2
        assert p[2] > 0.05 and 0 < u < width and 0 < v < height, (corner, u, v)


# ------------------------------------------------------------------ ur10_plate
def test_ur10_plate_holes_are_1cm_deep_in_the_face_towards_the_robot_axis_normal() -> None:
    scene = scene_of("ur10_plate")
    data = placements(scene, scene.q_init)
    plate = scene.object_pose(scene.q_init, "plate")
    holes = [h for h in scene.handles if h.startswith("plate/hole_")]
    assert len(holes) == 8
    for h in holes:
        M = plate.actInv(data.oMf[scene.handles[h].frame_id])
        assert M.translation[0] == pytest.approx(0.0)  # 1 cm behind the face at x = -0.01
        assert np.allclose(M.rotation[:, 0], [1, 0, 0])  # into the plate, normal to the face
        assert abs(M.translation[1]) < 0.3 - 0.05 and abs(M.translation[2]) < 0.2 - 0.05
        assert scene.handles[h].mask == (True, True, True, False, True, True)


def test_ur10_plate_scene_camera_sees_the_marker_face_on() -> None:
    scene = scene_of("ur10_plate")
    cam = scene.cameras["scene"]
    data = placements(scene, scene.q_init)
    marker = data.oMf[scene.markers["plate/front"].frame_id]
    p = data.oMf[cam.frame_id].actInv(marker.translation)
    width, height = cam.resolution
    f = height / 2 / np.tan(cam.fovy / 2)
    u, v = f * p[0] / p[2] + width / 2, f * p[1] / p[2] + height / 2
    assert p[2] > 0 and 0 < u < width and 0 < v < height
    assert (data.oMf[cam.frame_id].translation - marker.translation) @ marker.rotation[:, 2] > 0

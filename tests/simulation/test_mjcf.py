"""The MuJoCo model matches the scene: same kinematics, limits, frames and semantics."""

from __future__ import annotations

import mujoco
import numpy as np
import pinocchio as pin
import pytest

from manipulation.scene import build_scene
from manipulation.scene.frames import ContactSurface, FingerHold
from manipulation.simulation import Simulator, build_mujoco_model
from manipulation.simulation.mjcf import SUPPORT_THICKNESS, foot_gap, support_prism
from manipulation.spec.loader import parse_problem
from tests.simulation.conftest import PROBLEMS, compiled

TOLERANCE = 1e-6


def _pose(pos, mat) -> pin.SE3:
    return pin.SE3(np.asarray(mat).reshape(3, 3).copy(), np.asarray(pos).copy())


def _error(A: pin.SE3, B: pin.SE3) -> float:
    return float(np.abs(pin.log6(A.inverse() * B).vector).max())


def _both_kinematics(scene, mj, q):
    data = mujoco.MjData(mj.model)
    data.qpos[:] = mj.layout.qpos(q, mj.qpos_init)
    mujoco.mj_kinematics(mj.model, data)
    pdata = scene.model.createData()
    pin.framesForwardKinematics(scene.model, pdata, q)
    return data, pdata


def test_forward_kinematics_matches_pinocchio(bundled):
    scene, mj = bundled
    np.random.seed(3)
    worst = 0.0
    for _ in range(25):
        q = pin.randomConfiguration(scene.model)
        data, pdata = _both_kinematics(scene, mj, q)
        for g, site in mj.gripper_sites.items():
            worst = max(worst, _error(pdata.oMf[scene.grippers[g].frame_id], _pose(data.site_xpos[site], data.site_xmat[site])))
        for h, site in mj.handle_sites.items():
            worst = max(worst, _error(pdata.oMf[scene.handles[h].frame_id], _pose(data.site_xpos[site], data.site_xmat[site])))
        for o, body in mj.object_bodies.items():
            worst = max(worst, _error(pdata.oMf[scene.objects[o].frame_id], _pose(data.xpos[body], data.xmat[body])))
        for c, cam in mj.camera_ids.items():
            cv = data.cam_xmat[cam].reshape(3, 3) @ np.diag([1.0, -1.0, -1.0])  # MuJoCo looks along -z
            worst = max(worst, _error(pdata.oMf[scene.cameras[c].frame_id], _pose(data.cam_xpos[cam], cv)))
        for k, geom in mj.marker_geoms.items():
            worst = max(worst, _error(pdata.oMf[scene.markers[k].frame_id], _pose(data.geom_xpos[geom], data.geom_xmat[geom])))
    assert worst < TOLERANCE


def test_every_robot_link_is_a_body_at_the_pinocchio_link_frame():
    scene, mj = compiled("ur3_box_table")
    q = scene.q_init
    data, pdata = _both_kinematics(scene, mj, q)
    for link in ("ur3/tool0", "ur3/ee_link", "ur3/wrist_3_link"):
        body = mujoco.mj_name2id(mj.model, mujoco.mjtObj.mjOBJ_BODY, link)
        assert body > 0, link
        assert _error(pdata.oMf[scene.model.getFrameId(link)], _pose(data.xpos[body], data.xmat[body])) < TOLERANCE


def test_joint_limits_are_the_scene_limits():
    scene, mj = compiled("ur3_box_table")
    for s in mj.servos:
        joint = mj.model.actuator_trnid[s.position, 0]
        j = scene.model.joints[scene.model.getJointId(s.joint)]
        lo, hi = mj.model.jnt_range[joint]
        assert (lo, hi) == pytest.approx((scene.model.lowerPositionLimit[j.idx_q], scene.model.upperPositionLimit[j.idx_q]))
    elbow = mj.model.jnt_range[mujoco.mj_name2id(mj.model, mujoco.mjtObj.mjOBJ_JOINT, "ur3/elbow_joint")]
    assert tuple(elbow) == pytest.approx((-2.6, 2.6))  # the problem's override, not the URDF's


def test_objects_have_the_scene_mass():
    scene, mj = compiled("ur3_box_table")
    assert mj.model.body_mass[mj.object_bodies["box"]] == pytest.approx(scene.objects["box"].mass)


def test_each_weld_gripper_has_an_inactive_weld_per_handle():
    scene, mj = compiled("ur3_box_table")
    welds = {(g, h) for g, f in scene.grippers.items() if f.hold == "weld" for h in scene.handles}
    assert set(mj.welds) == welds and welds
    assert not any(mj.model.eq_active0[eq] for eq in mj.welds.values())


def test_finger_grippers_have_finger_servos_and_no_weld():
    scene, mj = compiled("panda_box")
    hand = scene.grippers["panda/hand"]
    assert isinstance(hand.hold, FingerHold)
    fingers = mj.fingers["panda/hand"]
    assert len(fingers.actuators) == len(hand.hold.joints)
    assert all(g != "panda/hand" for g, _ in mj.welds)
    # closing aims past 'closed' so that the fingers squeeze
    assert all(abs(c - o) > abs(h - o) for c, o, h in zip(fingers.closed, fingers.open, hand.hold.closed))


def test_cameras_as_declared():
    scene, mj = compiled("panda_box")
    for name, cam in scene.cameras.items():
        c = mj.camera_ids[name]
        assert tuple(mj.model.cam_resolution[c]) == cam.resolution
        assert np.deg2rad(mj.model.cam_fovy[c]) == pytest.approx(cam.fovy)
    assert mj.model.vis.global_.offwidth >= max(c.resolution[0] for c in scene.cameras.values())


def test_locked_joints_are_held_at_their_value():
    text = (PROBLEMS / "ur3_box_table.yaml").read_text()
    text = text.replace("      elbow_joint: [-2.6, 2.6]\n", "      elbow_joint: [-2.6, 2.6]\n    locked_joints: {wrist_3_joint: 0.5}\n")
    text = text.replace("1.5707963267948966, 0, 0, 0]}", "1.5707963267948966, 0, 0]}")
    scene = build_scene(parse_problem(text, PROBLEMS / "locked.yaml"))
    assert scene.locked == {"ur3/wrist_3_joint": 0.5}
    mj = build_mujoco_model(scene)
    sim = Simulator(mj)
    sim.step(500)
    wrist = mujoco.mj_name2id(mj.model, mujoco.mjtObj.mjOBJ_JOINT, "ur3/wrist_3_joint")
    assert sim.data.qpos[mj.model.jnt_qposadr[wrist]] == pytest.approx(0.5, abs=1e-4)
    pdata = scene.model.createData()
    pin.framesForwardKinematics(scene.model, pdata, sim.configuration())
    gripper = scene.grippers["ur3/gripper"].frame_id
    assert np.linalg.norm(pdata.oMf[gripper].translation - sim.gripper_pose("ur3/gripper").translation) < 1e-4


def _geoms_collide(model: mujoco.MjModel, a: int, b: int) -> bool:
    """MuJoCo's contact filter: type of one against the affinity of the other, either way."""
    return bool(model.geom_contype[a] & model.geom_conaffinity[b] or model.geom_contype[b] & model.geom_conaffinity[a])


def test_every_environment_contact_surface_has_a_support_whose_top_is_its_polygon(bundled):
    scene, mj = bundled
    surfaces = {n for n, s in scene.surfaces.items() if not s.on_object}
    assert set(mj.supports) == surfaces
    data = mujoco.MjData(mj.model)
    mujoco.mj_forward(mj.model, data)
    for name, geom in mj.supports.items():
        s = scene.surfaces[name]
        M = scene.model.frames[s.frame_id].placement
        mesh = mj.model.geom_dataid[geom]
        start = mj.model.mesh_vertadr[mesh]
        local = mj.model.mesh_vert[start:start + mj.model.mesh_vertnum[mesh]]
        world = local @ data.geom_xmat[geom].reshape(3, 3).T + data.geom_xpos[geom]
        # heights along the polygon's normal, from its plane: the top face is the plane
        heights = (world - M.act(s.centre)) @ (M.rotation @ s.normal)
        assert heights.max() == pytest.approx(0.0, abs=1e-6) and heights.min() == pytest.approx(-SUPPORT_THICKNESS, abs=1e-6)
        polygon = np.array([M.act(v) for v in s.vertices])
        assert all(np.min(np.linalg.norm(world - p, axis=1)) < 1e-6 for p in polygon)  # its corners (float32 vertices)


def test_supports_touch_objects_and_not_robots(bundled):
    scene, mj = bundled
    model = mj.model
    def owned_by(names) -> list[int]:  # colliding geoms of bodies named '<owner>/...'
        return [g for g in range(model.ngeom) if model.geom_contype[g] + model.geom_conaffinity[g]
                and mujoco.mj_id2name(model, mujoco.mjtObj.mjOBJ_BODY, model.geom_bodyid[g]).split("/")[0] in names]

    object_geoms, robot_geoms = owned_by(scene.objects), owned_by(scene.problem.robots)
    assert object_geoms and robot_geoms
    for support in mj.supports.values():
        assert all(_geoms_collide(model, support, g) for g in object_geoms)
        # the planner's collision model has no support: an arm between a polygon and the
        # solid below it is free there, and must be free here
        assert not any(_geoms_collide(model, support, g) for g in robot_geoms)
        assert not mujoco.MjvOption().geomgroup[model.geom_group[support]]  # not in the images


def _feet(mj) -> dict[str, int]:
    model = mj.model
    return {mujoco.mj_id2name(model, mujoco.mjtObj.mjOBJ_GEOM, g): g for g in range(model.ngeom)
            if (mujoco.mj_id2name(model, mujoco.mjtObj.mjOBJ_GEOM, g) or "").endswith("/foot")}


def test_a_polygon_below_its_object_gets_a_foot_that_only_the_ground_touches():
    # construction_set's placement (hpp_benchmark's) keeps every frame 2.5 cm above the
    # polygon: the 4 cm sphere stands 5 mm, the 1 cm thick cylinder 2 cm above it
    scene, mj = compiled("construction_set")
    gaps = {n: foot_gap(scene, s) for n, s in scene.surfaces.items() if s.on_object}
    assert gaps["sphere0/bottom"] == pytest.approx(0.005, abs=1e-6) and gaps["cylinder0/bottom"] == pytest.approx(0.02, abs=1e-6)
    feet, model = _feet(mj), mj.model
    assert set(feet) == {f"{n}/foot" for n in gaps}
    body = lambda g: mujoco.mj_id2name(model, mujoco.mjtObj.mjOBJ_BODY, model.geom_bodyid[g]).split("/")[0]
    colliding = [g for g in range(model.ngeom) if model.geom_contype[g] + model.geom_conaffinity[g] and g not in feet.values()]
    for name, foot in feet.items():
        assert body(foot) == name.split("/")[0]  # on the object's body: it moves with it
        for g in colliding:  # the ground and its support; no robot, no object (a sphere on a magnet crosses a foot)
            assert _geoms_collide(model, foot, g) == (body(g) == "ground" or g in mj.supports.values()), mujoco.mj_id2name(model, mujoco.mjtObj.mjOBJ_GEOM, g)
    # the feet carry no mass: each object weighs what it weighs without them
    import manipulation.simulation.mjcf as mjcf
    try:
        mjcf.FOOT_MIN_GAP, min_gap = np.inf, mjcf.FOOT_MIN_GAP
        bare = build_mujoco_model(scene)
    finally:
        mjcf.FOOT_MIN_GAP = min_gap
    assert _feet(bare) == {}
    for o in scene.objects:
        assert model.body_mass[mj.object_bodies[o]] == pytest.approx(bare.model.body_mass[bare.object_bodies[o]])


def test_a_polygon_on_its_object_has_no_foot():
    scene, mj = compiled("ur3_tower")  # the cubes' polygons are their faces
    assert all(abs(foot_gap(scene, s)) < 1e-6 for s in scene.surfaces.values() if s.on_object)
    assert _feet(mj) == {}


def test_a_support_prism_stands_behind_its_polygon_whatever_its_normal():
    wall = ContactSurface("wall/face", "wall", False, 0, 0,
                          np.array([[0, -0.1, 0], [0, 0.1, 0], [0, 0.1, 0.2], [0, -0.1, 0.2]], dtype=float), np.array([1.0, 0, 0]))
    turned = pin.SE3(pin.utils.rotate("z", np.pi / 2), np.array([1.0, 0, 0]))  # the face now looks along +y
    prism = support_prism(wall, turned, thickness=0.01)
    assert prism.shape == (8, 3)
    assert np.allclose(prism[:4], [turned.act(v) for v in wall.vertices])
    assert np.allclose(prism[4:] - prism[:4], [0, -0.01, 0])


def test_a_standing_robot_s_legs_carry_at_least_h_kv_of_armature():
    """MuJoCo's contact solver sizes the soles' forces against M, the implicit step moves
    the joints with M + h kv: a leg's armature is at least h kv, the other joints keep theirs."""
    from manipulation.simulation.mjcf import ARMATURE

    scene, mj = compiled("talos_box")
    m = mj.model
    legs, others = 0, 0
    for s in mj.servos:
        dof = m.jnt_dofadr[m.actuator_trnid[s.position, 0]]
        kv = m.actuator_gainprm[s.velocity, 0]
        if "/leg_" in s.joint:
            legs += 1
            assert m.dof_armature[dof] >= m.opt.timestep * kv - 1e-9 > ARMATURE
        else:
            others += 1
            assert m.dof_armature[dof] == pytest.approx(ARMATURE)
    assert legs == 12 and others > 0

"""The MuJoCo model matches the scene: same kinematics, limits, frames and semantics."""

from __future__ import annotations

import mujoco
import numpy as np
import pinocchio as pin
import pytest

from manipulation.scene import build_scene
from manipulation.scene.frames import FingerHold
from manipulation.simulation import Simulator, build_mujoco_model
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

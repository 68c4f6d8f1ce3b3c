"""The running simulation: servos hold and track, welds and fingers hold objects, the
ground truth reads and perturbs objects, cameras render."""

from __future__ import annotations

import mujoco
import numpy as np
import pinocchio as pin
import pytest

from manipulation.errors import ManipError
from manipulation.graph.checks import grasps_at
from manipulation.scene.frames import LayoutEntry
from manipulation.simulation import Simulator
from manipulation.simulation.layout import configuration_map
from manipulation.simulation.mjcf import JointServo, MujocoScene
from tests.simulation.conftest import compiled, grasp_configuration


def _hold(sim: Simulator, seconds: float) -> None:
    sim.step(round(seconds / sim.timestep))


def _move(sim: Simulator, q0: np.ndarray, q1: np.ndarray, duration: float) -> np.ndarray:
    """Servo along the straight joint path q0 -> q1 at constant speed; returns the last reference."""
    model = sim.mj.layout
    v = np.zeros(model.nv)
    robot = slice(0, len(sim.mj.servos))
    v[robot] = (q1[robot] - q0[robot]) / duration
    steps = round(duration / sim.timestep)
    for k in range(1, steps + 1):
        q_ref = q0.copy()
        q_ref[robot] = q0[robot] + v[robot] * k * sim.timestep
        sim.command(q_ref, v)
        sim.step()
    return q_ref


@pytest.mark.parametrize("name", ["ur3_box_table", "panda_box"])
def test_servos_hold_the_posture_under_gravity(name):
    scene, mj = compiled(name)
    sim = Simulator(mj)
    gripper = next(iter(scene.grippers))
    start = sim.gripper_pose(gripper).translation
    # a posture away from the init, where gravity torques are large
    q = scene.q_init.copy()
    q[1] += 0.4
    sim.reset(q)
    start = sim.gripper_pose(gripper).translation
    sim.command(q)
    _hold(sim, 1.0)
    assert np.linalg.norm(sim.gripper_pose(gripper).translation - start) < 1e-3


def test_servos_track_a_moving_reference():
    scene, mj = compiled("ur3_box_table")
    sim = Simulator(mj)
    q_ref = sim.configuration()
    v_ref = np.zeros(scene.nv)
    v_ref[:6] = [0.3, -0.2, 0.25, 0.3, -0.3, 0.4]
    worst = 0.0
    for _ in range(500):
        q_ref = pin.integrate(scene.model, q_ref, v_ref * sim.timestep)
        sim.command(q_ref, v_ref)
        sim.step()
        worst = max(worst, np.abs(sim.configuration()[:6] - q_ref[:6]).max())
    assert worst < 5e-3  # rad, at 0.2-0.4 rad/s
    assert np.allclose(sim.velocity()[:6], v_ref[:6], atol=0.02)


def test_weld_keeps_the_object_with_the_gripper():
    scene, mj = compiled("ur3_box_table")
    q = grasp_configuration(scene, "ur3/gripper", "box/handle", scene.q_init)
    sim = Simulator(mj, q)
    before = sim.gripper_pose("ur3/gripper").inverse() * sim.handle_pose("box/handle")
    assert np.linalg.norm(pin.log6(before).vector) < 1e-6
    sim.grasp("ur3/gripper", "box/handle")
    assert sim.weld_active("ur3/gripper", "box/handle")
    q_ref = _move(sim, q, grasp_configuration(scene, "ur3/gripper", "box/handle", q, offset=0.1), 1.0)
    box = sim.object_pose("box")
    assert box.translation[2] > 0.1  # lifted off the table
    rel = sim.gripper_pose("ur3/gripper").inverse() * sim.handle_pose("box/handle")
    assert np.linalg.norm(rel.translation) < 2e-3
    sim.release("ur3/gripper")
    assert not sim.weld_active("ur3/gripper", "box/handle")
    sim.command(q_ref)
    _hold(sim, 0.3)
    assert sim.object_pose("box").translation[2] < box.translation[2] - 0.05  # it falls


def test_weld_activation_does_not_pull_the_object():
    scene, mj = compiled("ur3_box_table")
    q = grasp_configuration(scene, "ur3/gripper", "box/handle", scene.q_init, offset=0.01)  # 1 cm short
    sim = Simulator(mj, q)
    box = sim.object_pose("box")
    sim.activate_weld("ur3/gripper", "box/handle")
    sim.command(q)
    _hold(sim, 0.2)
    assert np.linalg.norm(sim.object_pose("box").translation - box.translation) < 1e-3


def test_fingers_hold_the_box_by_friction():
    scene, mj = compiled("panda_box")
    q = grasp_configuration(scene, "panda/hand", "box/top", scene.q_init)
    sim = Simulator(mj, q)
    sim.command(q)
    sim.grasp("panda/hand", "box/top")
    _hold(sim, 0.3)
    _move(sim, q, grasp_configuration(scene, "panda/hand", "box/top", q, offset=0.1), 1.0)
    assert sim.object_pose("box").translation[2] > 0.1
    rel = sim.gripper_pose("panda/hand").inverse() * sim.handle_pose("box/top")
    assert np.linalg.norm(rel.translation) < 5e-3
    sim.release("panda/hand")
    _hold(sim, 0.5)
    assert sim.object_pose("box").translation[2] < 0.03  # back on the table


def test_set_object_pose_perturbs_the_object():
    scene, mj = compiled("ur3_box_table")
    sim = Simulator(mj)
    pose = sim.object_pose("box") * pin.SE3(pin.utils.rotate("z", 0.3), np.array([0.02, -0.01, 0.0]))
    sim.set_object_pose("box", pose)
    assert np.allclose(sim.object_pose("box").homogeneous, pose.homogeneous)
    q = sim.configuration()
    assert np.allclose(scene.object_pose(q, "box").homogeneous, pose.homogeneous)
    _hold(sim, 0.2)
    assert np.linalg.norm(sim.object_pose("box").translation - pose.translation) < 2e-3  # it rests there


def test_objects_rest_where_the_problem_places_them(bundled):
    # a contact surface is where objects rest; the solid below may stand lower (HPP's
    # ground of ur3_spheres: 1 cm, the tables: 1 mm): the supports hold them at the polygon
    # (construction_set's objects stand on feet: their polygons lie below their geometry)
    scene, mj = bundled
    held = {scene.handles[h].object for _, h in grasps_at(scene, scene.q_init)}
    loose = [o for o in scene.objects if o not in held]
    if not loose:
        pytest.skip("every object is held at init")
    sim = Simulator(mj)
    sim.command(scene.q_init)
    _hold(sim, 0.5)
    for obj in loose:
        placed, now = scene.object_pose(scene.q_init, obj), sim.object_pose(obj)
        assert np.linalg.norm(now.translation - placed.translation) < 2e-4, obj
        assert np.linalg.norm(pin.log3(placed.rotation.T @ now.rotation)) < 1e-3, obj


def test_a_rolling_sphere_stops():
    # rolling friction: without it, a sphere released with a spin rolls on for ever
    # (at 1 cm/s: 32 mm in the second, and on)
    scene, mj = compiled("ur3_spheres")
    sim = Simulator(mj)
    sim.command(scene.q_init)
    _hold(sim, 0.2)
    start = sim.object_pose("sphere0").translation
    dof = mj.model.jnt_dofadr[mj.model.body_jntadr[mj.object_bodies["sphere0"]]]
    radius = 0.02
    sim.data.qvel[dof:dof + 6] = [0.01, 0, 0, 0, 0.01 / radius, 0]  # rolling along x
    _hold(sim, 1.0)
    assert np.linalg.norm(sim.object_pose("sphere0").translation - start) < 2e-3
    assert np.linalg.norm(sim.data.qvel[dof:dof + 6]) < 1e-4


def test_unknown_weld_is_a_clear_error():
    _, mj = compiled("panda_box")
    sim = Simulator(mj)
    with pytest.raises(ManipError, match="no weld"):
        sim.activate_weld("panda/hand", "box/top")
    with pytest.raises(ManipError, match="no fingers"):
        compiled_ur3 = Simulator(compiled("ur3_box_table")[1])
        compiled_ur3.close_fingers("ur3/gripper")


def test_cameras_render_at_their_resolution():
    scene, mj = compiled("panda_box")
    with Simulator(mj) as sim:
        rgb = sim.render("scene")
        depth = sim.render("scene", depth=True)
    assert rgb.shape == (480, 640, 3) and rgb.dtype == np.uint8
    assert depth.shape == (480, 640) and 0.3 < float(np.median(depth)) < 3.0
    assert rgb.std() > 10  # not a blank image


def test_free_view_for_videos_and_the_offscreen_limit():
    scene, mj = compiled("ur3_box_table")  # no camera declared
    with Simulator(mj) as sim:
        image = sim.render_view((320, 240))
        assert image.shape == (240, 320, 3) and image.std() > 10
        with pytest.raises(ManipError, match="offscreen"):
            sim.render_view((1920, 1080))


WHEEL = """
<mujoco>
  <worldbody>
    <body name="wheel"><joint name="r/wheel" type="hinge" axis="0 0 1" limited="false"/><geom size="0.1" mass="1"/></body>
  </worldbody>
  <actuator>
    <position name="p" joint="r/wheel" kp="10"/>
    <velocity name="v" joint="r/wheel" kv="1"/>
  </actuator>
</mujoco>
"""


def test_a_continuous_joint_is_driven_the_short_way_round():
    model = mujoco.MjModel.from_xml_string(WHEEL)
    layout = configuration_map((LayoutEntry("r/wheel", "joint", 0, 2, 0, 1),), model, 2, 1)
    mj = MujocoScene(model, layout, np.array([-np.pi + 0.1]), (JointServo("r/wheel", 0, 1),), {}, {}, {}, {}, {}, {}, {}, {})
    sim = Simulator(mj)
    target = np.pi - 0.1
    sim.command(np.array([np.cos(target), np.sin(target)]), np.array([0.5]))
    assert sim.data.ctrl[0] == pytest.approx(-np.pi - 0.1)  # -0.2 rad, not +6.08
    assert sim.data.ctrl[1] == pytest.approx(0.5)

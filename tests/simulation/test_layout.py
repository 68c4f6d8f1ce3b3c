"""Our configuration and velocity vectors against MuJoCo's qpos/qvel."""

from __future__ import annotations

import mujoco
import numpy as np
import pinocchio as pin
import pytest

from manipulation.errors import ManipError
from manipulation.scene.frames import LayoutEntry
from manipulation.simulation.layout import configuration_map


def test_configuration_round_trips(bundled):
    scene, mj = bundled
    np.random.seed(5)
    for _ in range(10):
        q = pin.randomConfiguration(scene.model)
        back = mj.layout.configuration(mj.layout.qpos(q, mj.qpos_init))
        assert np.allclose(pin.difference(scene.model, q, back), 0.0, atol=1e-12)


def test_velocity_convention_matches_pinocchio(bundled):
    """Integrating our v in pinocchio and MuJoCo's qvel in MuJoCo reach the same configuration."""
    scene, mj = bundled
    rng = np.random.default_rng(2)
    np.random.seed(2)
    q = pin.randomConfiguration(scene.model)
    v = rng.normal(size=scene.nv)
    qpos = mj.layout.qpos(q, mj.qpos_init)
    qvel = mj.layout.qvel(v, qpos, np.zeros(mj.model.nv))
    assert np.allclose(mj.layout.velocity(qvel, qpos), v)
    dt = 1e-6  # the two integrators differ at second order (exp on SE(3) vs per-part)
    mujoco.mj_integratePos(mj.model, qpos, qvel, dt)
    assert np.allclose(pin.difference(scene.model, q, mj.layout.configuration(qpos)) / dt, v, atol=1e-6)


CONTINUOUS = """
<mujoco>
  <worldbody>
    <body name="wheel"><joint name="r/wheel" type="hinge" limited="false"/><geom size="0.1" mass="1"/></body>
    <body name="arm"><joint name="r/slide" type="slide"/><geom size="0.1" mass="1"/></body>
    <body name="o/base_link"><freejoint name="o/root_joint"/><geom size="0.1" mass="1"/></body>
  </worldbody>
</mujoco>
"""
LAYOUT = (
    LayoutEntry("r/wheel", "joint", 0, 2, 0, 1),  # pinocchio's continuous joint: (cos t, sin t)
    LayoutEntry("r/slide", "joint", 2, 1, 1, 1),
    LayoutEntry("o", "object", 3, 7, 2, 6),
)


def test_continuous_joint_is_an_angle_in_mujoco():
    model = mujoco.MjModel.from_xml_string(CONTINUOUS)
    layout = configuration_map(LAYOUT, model, 10, 8)
    q = np.array([np.cos(2.5), np.sin(2.5), 0.3, 1, 2, 3, 0, 0, np.sin(0.2), np.cos(0.2)])
    qpos = layout.qpos(q, model.qpos0)
    assert qpos[0] == pytest.approx(2.5) and qpos[1] == pytest.approx(0.3)
    assert qpos[5:9] == pytest.approx([np.cos(0.2), 0, 0, np.sin(0.2)])  # w x y z
    assert layout.configuration(qpos) == pytest.approx(q)
    v = np.arange(1.0, 9.0)
    assert layout.velocity(layout.qvel(v, qpos, np.zeros(8)), qpos) == pytest.approx(v)


def test_a_joint_missing_from_the_model_is_named():
    model = mujoco.MjModel.from_xml_string(CONTINUOUS)
    with pytest.raises(ManipError, match="no joint 'r/elbow'"):
        configuration_map((LayoutEntry("r/elbow", "joint", 0, 1, 0, 1),), model, 1, 1)

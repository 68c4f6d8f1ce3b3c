"""What a held object weighs: a URDF object takes the problem's mass, and the servos of
the joints carrying a gripper that holds an object by its weld are tuned on the object
too (back to the robot's own inertia at the release)."""

from __future__ import annotations

import numpy as np
import pytest

from manipulation.simulation import Simulator

from .conftest import compiled


def _gains(sim: Simulator) -> np.ndarray:
    return np.array([sim.model.actuator_gainprm[s.position, 0] for s in sim.mj.servos])


def test_a_weld_grasp_stiffens_the_servos_that_carry_the_object_until_the_release() -> None:
    scene, mj = compiled("ur3_box_table")
    with Simulator(mj) as sim:
        free = _gains(sim)
        sim.grasp("ur3/gripper", "box/handle")
        held = _gains(sim)
        # every UR3 joint carries the gripper; the box (0.1 kg, tens of cm out) adds to each
        assert np.all(held > free)
        sim.release("ur3/gripper")
        np.testing.assert_allclose(_gains(sim), free)
        sim.grasp("ur3/gripper", "box/handle")
        sim.reset()
        np.testing.assert_allclose(_gains(sim), free)


@pytest.mark.slow
def test_romeo_stands_and_holds_the_placard_under_its_servos() -> None:
    """The placard takes romeo_placard's 0.1 kg (its URDF says 5 kg), the left arm holds it
    where it is for a second, and Romeo keeps its feet."""
    scene, mj = compiled("romeo_placard")
    placard = scene.objects["placard"]
    body = mj.object_bodies["placard"]
    assert mj.model.body_mass[body] == pytest.approx(0.1)
    with Simulator(mj) as sim:
        q0 = sim.configuration()
        sim.grasp("romeo/l_hand", "placard/low")
        for _ in range(5):
            sim.command(q0)
            sim.step(100)
        q = sim.configuration()
        arm = scene.robot_slice()
        assert np.max(np.abs(q[arm][7:] - q0[arm][7:])) < 0.02  # rad: the joints, root aside
        assert abs(q[placard.idx_q + 2] - q0[placard.idx_q + 2]) < 0.01
        assert abs(q[2] - q0[2]) < 0.005  # the root: settled on the floor 1-2 mm below, no fall


def test_a_weld_held_object_does_not_collide_with_its_hand_until_the_release() -> None:
    """While a weld holds the placard, the bodies rigid with that hand (wrist, gripper, the
    locked fingers: planning's gripper body) do not collide with it; the other hand's do,
    and the release and a reset bring the contacts back."""
    scene, mj = compiled("romeo_placard")
    m = mj.model
    body = mj.object_bodies["placard"]

    def excluded(link: str) -> bool:
        pair = sorted((m.body(link).id, body))
        return (pair[0] << 16) + pair[1] in set(m.exclude_signature.tolist())

    with Simulator(mj) as sim:
        assert not excluded("romeo/l_wrist")
        sim.grasp("romeo/l_hand", "placard/low")
        assert excluded("romeo/l_wrist") and excluded("romeo/l_gripper") and excluded("romeo/LFinger11Link")
        assert not excluded("romeo/r_wrist")
        sim.release("romeo/l_hand")
        assert not excluded("romeo/l_wrist")
        sim.grasp("romeo/l_hand", "placard/low")
        sim.reset()
        assert not excluded("romeo/l_wrist")


def test_a_weak_joint_carrying_a_payload_is_not_tuned_past_its_torque_limit() -> None:
    """Romeo's wrist pitch (0.6 N m) tuned on the placard it carries: its stiffness reaches
    the torque limit no closer than SATURATION_ERROR to its reference, while the other
    arm, which carries nothing, keeps the bandwidth it is built with."""
    from manipulation.simulation.simulator import SATURATION_ERROR

    scene, mj = compiled("romeo_placard")
    with Simulator(mj) as sim:
        m = sim.model
        sim.grasp("romeo/l_hand", "placard/low")
        by_joint = {m.joint(int(m.actuator_trnid[s.position, 0])).name: s for s in mj.servos}
        wrist, other = by_joint["romeo/LWristPitch"], by_joint["romeo/RWristPitch"]

        def bandwidth(s) -> float:  # kp = I w^2 and kv = 2 I w
            return 2 * m.actuator_gainprm[s.position, 0] / m.actuator_gainprm[s.velocity, 0]

        limit = m.jnt_actfrcrange[m.joint("romeo/LWristPitch").id, 1]
        assert m.actuator_gainprm[wrist.position, 0] * SATURATION_ERROR == pytest.approx(limit)
        assert bandwidth(wrist) < 0.5 * wrist.bandwidth
        assert bandwidth(other) == pytest.approx(other.bandwidth)

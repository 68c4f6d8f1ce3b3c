"""A standing robot's stacks: the feet and the CoM-in-polygon inequality on top, and the
inequality stops a posture that would carry the CoM out of the polygon, with both solvers."""

from __future__ import annotations

import dataclasses

import numpy as np
import pinocchio as pin
import pytest

from manipulation.control import Controller, JointTrajectory, stack_for_segment
from manipulation.control.solvers import PseudoInverseSolver, QPCascade
from manipulation.control.state import robot_velocity_count
from manipulation.control.tasks.balance import ComInSupportTask, FootContactTask

from .conftest import scene_of, state_at


@pytest.fixture(scope="module")
def talos():
    return scene_of("talos_box")


def leaning_posture(scene, shift: float) -> np.ndarray:
    """The init with the floating base pushed forward by ``shift``: its CoM over the toes or past them."""
    q = scene.q_init.copy()
    i = scene.roots["talos"].idx_q
    q[i] += shift
    return q


def test_a_standing_robot_has_its_feet_then_its_com_above_the_transition(talos):
    traj = JointTrajectory.constant(talos.model, talos.q_init, 0.0, 1.0)
    stack = stack_for_segment(talos, "transit", traj)
    assert [lv.name for lv in stack.levels] == ["feet", "com", "posture"]
    assert all(isinstance(t, FootContactTask) for t in stack.levels[0].tasks) and len(stack.levels[0].tasks) == 2
    com = stack.levels[1].tasks[0]
    assert isinstance(com, ComInSupportTask)
    _, _, g = com.linear_inequality(state_at(talos, talos.q_init))
    assert np.all(g < 0)  # the init stands inside the shrunk polygon
    assert stack.describe()["levels"][2]["tasks"][0]["inequality"] is True


def _drive(scene, solver, target: np.ndarray, balance: bool = True, seconds: float = 3.0, dt: float = 0.005):
    """Run the transit stack toward ``target`` kinematically (q integrated from the command),
    without its CoM level unless ``balance``; the largest CoM row value and foot pose error seen."""
    traj = JointTrajectory.constant(scene.model, target, 0.0, seconds)
    stack = stack_for_segment(scene, "transit", traj)
    com, feet = stack.levels[1].tasks[0], stack.levels[0].tasks
    if not balance:
        stack = dataclasses.replace(stack, levels=tuple(lv for lv in stack.levels if lv.name != "com"))
    ctrl = Controller.for_scene(scene, solver=solver)
    ctrl.set_stack(stack, 0.0)
    nv = robot_velocity_count(scene)
    q, worst_g, worst_foot = scene.q_init.copy(), -np.inf, 0.0
    for k in range(int(seconds / dt)):
        out = ctrl.step(q, k * dt)
        v = np.zeros(scene.model.nv)
        v[:nv] = out.qdot
        q = pin.integrate(scene.model, q, v * dt)
        state = state_at(scene, q, k * dt)
        worst_g = max(worst_g, float(np.max(com.compute_error(state))))
        worst_foot = max(worst_foot, max(float(np.linalg.norm(f.compute_error(state))) for f in feet))
    return q, worst_g, worst_foot


@pytest.mark.parametrize("solver", [QPCascade(), PseudoInverseSolver()], ids=["hqp", "pinv"])
def test_the_com_stops_at_the_margin_while_the_feet_hold(talos, solver):
    # the posture pulls the base 80 cm forward; the feet hold, so the legs lean the body over the toes
    target = leaning_posture(talos, 0.8)
    _, unbalanced, _ = _drive(talos, solver, target, balance=False)
    assert unbalanced > 0.02  # without the CoM level the CoM goes 2 cm past the shrunk edge
    q, worst_g, worst_foot = _drive(talos, solver, target)
    assert worst_foot < 1e-3  # the feet do not move
    assert -2e-3 < worst_g < 2e-3  # the CoM went to the margin and stopped there
    # the posture got as far as balance let it: the base moved forward
    i = talos.roots["talos"].idx_q
    assert q[i] - talos.q_init[i] > 0.02


def test_a_standing_robot_s_posture_takes_the_standing_gain(talos):
    """Its posture moves its whole body over its feet: the gentler standing_posture_gain;
    a robot that does not stand keeps posture_gain."""
    from .conftest import scene_of

    traj = JointTrajectory.constant(talos.model, talos.q_init, 0.0, 1.0)
    posture = stack_for_segment(talos, "transit", traj).levels[-1].tasks[0]
    settings = talos.problem.controller
    assert posture.gain.value == settings.standing_posture_gain < settings.posture_gain
    panda = scene_of("panda_box")
    traj = JointTrajectory.constant(panda.model, panda.q_init, 0.0, 1.0)
    assert stack_for_segment(panda, "transit", traj).levels[-1].tasks[0].gain.value == panda.problem.controller.posture_gain

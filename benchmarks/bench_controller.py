"""Controller step time (state kinematics + every task + every QP of the hierarchy) on the
Panda of problems/panda_box.yaml, in closed loop at 500 Hz, box measured 2 cm off its plan;
and on the Talos of problems/talos_box.yaml (feet, CoM inequality, grasp, posture: four
levels over the 27 velocity variables of its base and unlocked joints), its posture pulled
toward a lean its CoM inequality stops; and on the same Talos with none of its joints
locked (its 32 joints and its base: 38 velocity variables).

Prints one JSON line per configuration: median and 99th percentile of the step time, as
wall-clock time and as this thread's CPU time (the latter hardly moves when other
processes load the machine; the load average is printed alongside).
    python benchmarks/bench_controller.py [--steps N]
"""

from __future__ import annotations

import argparse
import dataclasses
import json
import os
import platform
import time
from pathlib import Path

import numpy as np
import pinocchio as pin

from manipulation.control import CenterOfMassTask, Controller, JointTrajectory, Level, make_solver, stack_for_segment
from manipulation.scene import build_scene
from manipulation.spec import load_problem

PROBLEMS = Path(__file__).resolve().parents[1] / "problems"
PROBLEM = PROBLEMS / "panda_box.yaml"
DT = 0.002


def approach_trajectory(scene, duration: float = 3.0) -> JointTrajectory:
    """q_init to 5 cm above the handle, by damped Gauss-Newton: a stand-in for a plan."""
    model, data = scene.model, scene.model.createData()
    g, h = scene.grippers["panda/hand"].frame_id, scene.handles["box/top"].frame_id
    pregrasp = pin.SE3(np.eye(3), np.array([-0.05, 0.0, 0.0]))
    q = scene.q_init.copy()
    for _ in range(60):
        pin.computeJointJacobians(model, data, q)
        pin.updateFramePlacements(model, data)
        E = (data.oMf[h] * pregrasp).actInv(data.oMf[g])
        J = (pin.Jlog6(E) @ pin.getFrameJacobian(model, data, g, pin.LOCAL))[:, :7]
        dv = np.zeros(model.nv)
        dv[:7] = -0.5 * J.T @ np.linalg.solve(J @ J.T + 1e-4 * np.eye(6), pin.log6(E).vector)
        q = pin.integrate(model, q, dv)
        q[:7] = np.clip(q[:7], model.lowerPositionLimit[:7] + 0.05, model.upperPositionLimit[:7] - 0.05)
    s = np.linspace(0.0, 1.0, 61)
    return JointTrajectory.from_waypoints(model, duration * s, [pin.interpolate(model, scene.q_init, q, x) for x in s])


def with_balance(stack):
    """The stack with a system level (centre of mass over the base) above the transition."""
    balance = Level("system", (CenterOfMassTask("balance", np.array([0.0, 0.0])),))
    return dataclasses.replace(stack, levels=(balance,) + stack.levels)


def talos_stack(scene):
    """A grasp of the box by the right hand while the posture pulls the base 80 cm forward."""
    target = scene.q_init.copy()
    target[scene.roots["talos"].idx_q] += 0.8
    s = np.linspace(0.0, 1.0, 31)
    traj = JointTrajectory.from_waypoints(scene.model, 3.0 * s, [pin.interpolate(scene.model, scene.q_init, target, x) for x in s])
    return stack_for_segment(scene, "grasp", traj, gripper="talos/right_gripper", handle="box/top")


def unlocked(path: Path):
    """The scene of ``path`` with no joint locked."""
    import yaml

    from manipulation.spec.loader import parse_problem

    data = yaml.safe_load(path.read_text())
    for robot in data["robots"].values():
        robot.pop("locked_joints", None)
    return build_scene(parse_problem(yaml.safe_dump(data), path))


def run(scene, stack, solver: str, steps: int, problem: str = "panda_box") -> dict:
    ctrl = Controller.for_scene(scene, make_solver(solver))
    ctrl.set_stack(stack, 0.0)
    box = scene.object_pose(scene.q_init, "box")
    measured = {"box": pin.SE3(box.rotation, box.translation + np.array([0.02, -0.01, 0.0]))}
    q, t, times, cpu = scene.q_init.copy(), 0.0, [], []
    dv = np.zeros(scene.nv)
    nq, nv = ctrl.nq_robot, ctrl.nv
    for _ in range(steps):
        start_cpu = time.thread_time()  # first: the CPU clock costs tens of microseconds to read
        start = time.perf_counter()
        out = ctrl.step(q[:nq], t, measured)
        times.append(time.perf_counter() - start)
        cpu.append(time.thread_time() - start_cpu)
        dv[:nv] = out.qdot * DT
        q = pin.integrate(scene.model, q, dv)
        t += DT
    ms = 1e3 * np.array(times[10:])  # the first steps build the QPs
    cpu_ms = 1e3 * np.array(cpu[10:])
    return {"bench": "controller_step", "problem": problem, "robot_velocity_variables": nv, "solver": solver,
            "levels": 1 + len(stack.levels), "qp_levels": len(stack.levels), "steps": len(ms),
            "median_ms": round(float(np.median(ms)), 4), "p99_ms": round(float(np.percentile(ms, 99)), 4),
            "max_ms": round(float(ms.max()), 4), "cpu_median_ms": round(float(np.median(cpu_ms)), 4),
            "cpu_p99_ms": round(float(np.percentile(cpu_ms, 99)), 4), "target_median_ms": 1.0 if problem == "panda_box" else 2.0,
            "robot_joints": nv - sum(6 if r.kind == "freeflyer" else 3 for r in scene.roots.values()),
            "load_average": round(os.getloadavg()[0], 2), "cpus": os.cpu_count(), "python": platform.python_version()}


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--steps", type=int, default=1500)
    args = parser.parse_args()
    scene = build_scene(load_problem(PROBLEM))
    grasp = stack_for_segment(scene, "grasp", approach_trajectory(scene), gripper="panda/hand", handle="box/top")
    for stack in (grasp, with_balance(grasp)):
        for solver in ("hqp", "pinv"):
            print(json.dumps(run(scene, stack, solver, args.steps)), flush=True)
    for name, talos in (("talos_box", build_scene(load_problem(PROBLEMS / "talos_box.yaml"))),
                        ("talos_box, no joint locked", unlocked(PROBLEMS / "talos_box.yaml"))):
        for solver in ("hqp", "pinv"):
            print(json.dumps(run(talos, talos_stack(talos), solver, args.steps, name)), flush=True)


if __name__ == "__main__":
    main()

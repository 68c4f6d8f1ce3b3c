#!/usr/bin/env python
"""HPP's side of the scaling benchmark (``benchmarks/bench_scaling.py``): a UR3 + gripper
moves ``--n`` spheres, each from an arc of radius 0.25 m to one of 0.35 m
(``spheres_layout.py``, the layout our generated problem files use too).

Models as in hpp_benchmark's ur3-spheres (example-robot-data ``ur3_gripper``,
hpp_environments ``construction_set/sphere`` and ``ground``), HPP's UR3 bounds, sphere roots
bounded to x, y in [-1, 1], z in [-0.1, 1]; the handle's mask drops the rotation about its
approach axis (a sphere is symmetric); placement written by hand (z = 0.02, roll = pitch
= 0, complement x, y, yaw; preplacement z = 0.1), which is what our polygon on the ground
fixes; the placement complement kept on pregrasp -> intersec as hpp_benchmark does. Security
margin 0.01 (our default) through ``SecurityMargins``, 0 between the gripper and what it
holds and between a placed sphere and the ground.

    $HPP_VENV/bin/python benchmarks/hpp/bench_hpp_spheres_n.py --n 3 --planner spf --runs 10
"""

from __future__ import annotations

import os
import sys

sys.path.insert(0, os.path.dirname(os.path.abspath(__file__)))
from hpp_common import (apply_margins, apply_settings, common_arguments, comparison, finish,  # noqa: E402
                        load_ur3, main, reproducible)

if __name__ == "__main__":
    reproducible()

import argparse  # noqa: E402

import numpy as np  # noqa: E402

from spheres_layout import ARM, Z, goal_positions, init_positions  # noqa: E402

ENV = "package://hpp_environments/{}/construction_set/{}.{}"
MARGIN = 0.01


def placement_constraints(robot, obj: str) -> dict:
    """On the ground (z, roll, pitch), its complement (x, y, yaw), the pair as a locked
    joint, and 8 cm above it before a release."""
    from pinocchio import SE3, Quaternion
    from pyhpp.constraints import Implicit, LockedJoint, Transformation

    jid = robot.model().getJointId(obj + "/root_joint")
    on_ground = SE3(Quaternion(1, 0, 0, 0), np.array([0, 0, Z]))
    above = SE3(Quaternion(1, 0, 0, 0), np.array([0, 0, Z + 0.08]))
    fixed, free = [False, False, True, True, True, False], [True, True, False, False, False, True]

    def implicit(name, pose, mask, kind):
        return Implicit(Transformation(name, robot, jid, SE3.Identity(), pose, mask), comparison(*[kind] * 3), [True] * 3)

    return {
        f"place_{obj}": implicit(f"place_{obj}", on_ground, fixed, "EqualToZero"),
        f"place_{obj}/complement": implicit(f"place_{obj}/complement", on_ground, free, "Equality"),
        f"place_{obj}/hold": LockedJoint(robot, obj + "/root_joint", np.array([0, 0, Z, 0, 0, 0, 1.0]),
                                         comparison("Equality", "Equality", "EqualToZero", "EqualToZero",
                                                    "EqualToZero", "Equality")),
        f"preplace_{obj}": implicit(f"preplace_{obj}", above, fixed, "EqualToZero"),
    }


def build(n: int, planner_kind: str, max_iter: int, timeout: float) -> dict:
    from pinocchio import SE3
    from pyhpp.manipulation import Device, Graph, Problem, urdf
    from pyhpp.manipulation.constraint_graph_factory import ConstraintGraphFactory

    robot = Device(f"ur3-{n}-spheres")
    load_ur3(robot, "ur3", SE3.Identity())
    objects = [f"sphere{i}" for i in range(n)]
    for o in objects:
        urdf.loadModel(robot, 0, o, "freeflyer", ENV.format("urdf", "sphere", "urdf"), ENV.format("srdf", "sphere", "srdf"),
                       SE3.Identity())
        robot.setJointBounds(o + "/root_joint", [-1, 1, -1, 1, -0.1, 1] + [-1.0001, 1.0001] * 4)
        robot.handles()[o + "/handle"].mask = [True, True, True, False, True, True]
    urdf.loadModel(robot, 0, "ground", "anchor", ENV.format("urdf", "ground", "urdf"), ENV.format("srdf", "ground", "srdf"),
                   SE3.Identity())

    problem = Problem(robot)
    graph = Graph("graph", robot, problem)
    graph.maxIterations(40)
    graph.errorThreshold(1e-4)
    constraints = {}
    for o in objects:
        c = placement_constraints(robot, o)
        graph.registerConstraints(c[f"place_{o}"], c[f"place_{o}/complement"], c[f"place_{o}/hold"])
        constraints.update(c)
    factory = ConstraintGraphFactory(graph, constraints)
    factory.setGrippers(["ur3/gripper"])
    factory.setObjects(objects, [[o + "/handle"] for o in objects], [[] for _ in objects])
    factory.generate()
    for i, o in enumerate(objects):
        for name in (f"ur3/gripper > {o}/handle | f_23", f"ur3/gripper < {o}/handle | 0-{i}_32"):
            graph.addNumericalConstraintsToTransition(graph.getTransition(name), [constraints[f"place_{o}/complement"]])
    apply_margins(problem, factory, robot, ["ur3", *objects], MARGIN)
    # the hand-written placements are no contact surfaces, so SecurityMargins cannot know
    # that a sphere lies on the ground: no margin there (as ours has none for a placed object)
    for t in graph.getTransitions():
        for o in objects:
            graph.setSecurityMarginForTransition(t, o + "/root_joint", "universe", 0.0)
    settings = apply_settings(problem, robot)
    graph.initialize()

    def configuration(spots):
        return np.array(ARM + sum((list(p) + [0, 0, 0, 1.0] for p in spots), []))

    q_init, q_goal = configuration(init_positions(n)), configuration(goal_positions(n))
    return finish(problem, graph, robot, planner_kind, max_iter, timeout, q_init, q_goal, settings)


def cli() -> None:
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("--n", type=int, required=True, help="number of spheres")
    common_arguments(ap)
    args = ap.parse_args()
    main(f"ur3_{args.n}_spheres", lambda: build(args.n, args.planner, args.max_iter, args.timeout), args)


if __name__ == "__main__":
    cli()

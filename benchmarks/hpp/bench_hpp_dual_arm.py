#!/usr/bin/env python
"""HPP's side of ``problems/dual_arm_handover.yaml`` and ``problems/dual_arm_carry.yaml``
(pyhpp 9.0.2, no CORBA), with the same geometry as the YAML files.

Both: two UR3 + gripper (example-robot-data ``ur3_gripper.urdf/srdf``), ``left`` at the
origin, ``right`` at (0.8, 0, 0) turned by pi about z, HPP's UR3 bounds; a 0.2 x 0.04 x
0.04 bar (free-flyer bounded by the problem's workspace) with handles ``bar/left_end`` and
``bar/right_end`` 7 cm either side of its centre, clearance 0.025; each gripper may hold
the end on its own side only (factory rules, HPP's regular expressions).

* ``handover``: the bar lies on a table only the left arm reaches (contact surfaces
  ``left_table/top``, ``right_table/top``, bar ``bar/bottom``); it must end on the other.
  Our YAML leaves the goal joints free; HPP needs a goal configuration, so its arms return
  to their initial posture (one transit more than ours may take).
* ``carry``: no contact surface, so the bar is only ever held (a rule drops the state
  where no gripper holds it); init and goal both hold it with both grippers (given joints),
  a 12 cm wall between the two bar poses.

Security margins as our planner keeps them (``planner.security_margin``: 0.01 m, 0.005 m
on carry) through pyhpp's ``SecurityMargins`` on every transition, 0 between a gripper and
what it holds and between a placed bar and its table. HPP applies the margin on the
approach transitions too, where ours keeps none (see docs/planning.md).

    $HPP_VENV/bin/python benchmarks/hpp/bench_hpp_dual_arm.py --problem handover --planner spf --runs 10
    HPP_SETTINGS=defaults $HPP_VENV/bin/python benchmarks/hpp/bench_hpp_dual_arm.py --problem carry --planner mrrt --timeout 60

Prints ``# ...`` comment lines, one ``RUN {json}`` line per run, then ``SUMMARY {json}``.
"""

from __future__ import annotations

import os
import sys

sys.path.insert(0, os.path.dirname(os.path.abspath(__file__)))
from hpp_common import (apply_margins, apply_settings, common_arguments, finish, load_ur3, main,  # noqa: E402
                        project, reproducible)

if __name__ == "__main__":
    reproducible()

import argparse  # noqa: E402
from math import pi  # noqa: E402

import numpy as np  # noqa: E402

WORKSPACE = [-0.4, 1.2, -0.6, 0.6, -0.1, 0.8]
REST = [pi / 6, -pi / 2, pi / 2, 0.0, 0.0, 0.0]
# a handle's frame as x y z qw qx qy qz (SRDF order); the YAML writes quaternions x y z w
DOWN = "0.7071067811865476 0 0.7071067811865476 0"  # x axis down
DOWN_TURNED = "0 0.7071067811865476 0 -0.7071067811865476"  # the same, turned by pi about it

PROBLEMS = {
    "handover": {
        "margin": 0.01,
        "left_end": DOWN, "right_end": DOWN,
        "bar_contact": True,
        # name -> (size, centre, contact polygon in the body frame or None)
        "environment": {
            "left_table": ([0.3, 0.2, 0.02], [-0.05, 0.3, -0.011],
                           [[-0.15, -0.1, 0.011], [0.15, -0.1, 0.011], [0.15, 0.1, 0.011], [-0.15, 0.1, 0.011]]),
            "right_table": ([0.3, 0.2, 0.02], [0.85, -0.3, -0.011],
                            [[-0.15, -0.1, 0.011], [0.15, -0.1, 0.011], [0.15, 0.1, 0.011], [-0.15, 0.1, 0.011]]),
        },
        "init": (REST, REST, [-0.05, 0.3, 0.02]),
        "goal": (REST, REST, [0.85, -0.3, 0.02]),
        "state": "free",
    },
    "carry": {
        "margin": 0.005,
        "left_end": DOWN_TURNED, "right_end": DOWN,
        "bar_contact": False,
        "environment": {
            "floor": ([1.6, 1.2, 0.02], [0.4, 0.0, -0.012], None),
            "wall": ([0.3, 0.04, 0.12], [0.4, 0.0, 0.06], None),
        },
        "init": ([0.249428960, -0.969332032, 1.786411930, -2.387876220, -1.570796326, 0.249428960],
                 [-0.840298871, -0.969332032, 1.786411930, -2.387876220, -1.570796328, -0.840298871],
                 [0.4, 0.2, 0.06]),
        "goal": ([-0.840298871, -0.969332032, 1.786411930, -2.387876220, -1.570796328, -0.840298871],
                 [0.249428960, -0.969332032, 1.786411930, -2.387876220, -1.570796326, 0.249428960],
                 [0.4, -0.2, 0.06]),
        "state": "left/gripper grasps bar/left_end : right/gripper grasps bar/right_end",
    },
}


def box_urdf(name: str, size, mass: float | None = None) -> str:
    inertial = (f'<inertial><mass value="{mass}"/><inertia ixx="1e-4" ixy="0" ixz="0" iyy="1e-4" iyz="0" izz="1e-4"/>'
                "</inertial>") if mass else ""
    box = f'<geometry><box size="{size[0]} {size[1]} {size[2]}"/></geometry>'
    return (f'<robot name="{name}"><link name="base_link">{inertial}<visual>{box}</visual>'
            f"<collision>{box}</collision></link></robot>")


def contact_srdf(name: str, contact: str, polygon) -> str:
    body = ""
    if polygon is not None:
        points = "  ".join(" ".join(str(c) for c in p) for p in polygon)
        body = (f'<contact name="{contact}"><link name="base_link"/><point> {points} </point>'
                f"<shape> {len(polygon)} {' '.join(str(i) for i in range(len(polygon)))} </shape></contact>")
    return f'<robot name="{name}">{body}</robot>'


def bar_srdf(spec: dict) -> str:
    handles = "".join(f'<handle name="{h}" clearance="0.025"><position> {x} 0 0 {spec[h]} </position>'
                      f'<link name="base_link"/></handle>' for h, x in (("left_end", -0.07), ("right_end", 0.07)))
    contact = contact_srdf("bar", "bottom", [[-0.1, -0.02, -0.02], [-0.1, 0.02, -0.02], [0.1, 0.02, -0.02],
                                            [0.1, -0.02, -0.02]]) if spec["bar_contact"] else '<robot name="bar"></robot>'
    return contact.replace("</robot>", handles + "</robot>")


def build(name: str, planner_kind: str, max_iter: int, timeout: float) -> dict:
    from pinocchio import SE3, Quaternion
    from pyhpp.manipulation import Device, Graph, Problem, urdf
    from pyhpp.manipulation.constraint_graph_factory import ConstraintGraphFactory, Rule

    spec = PROBLEMS[name]
    robot = Device("dual-arm-" + name)
    load_ur3(robot, "left", SE3.Identity())
    load_ur3(robot, "right", SE3(Quaternion(0, 0, 0, 1), np.array([0.8, 0.0, 0.0])))  # (w, x, y, z): pi about z
    urdf.loadModelFromString(robot, 0, "bar", "freeflyer", box_urdf("bar", [0.2, 0.04, 0.04], 0.1), bar_srdf(spec),
                             SE3.Identity())
    robot.setJointBounds("bar/root_joint", WORKSPACE + [-1.0001, 1.0001] * 4)
    contacts = []
    for body, (size, centre, polygon) in spec["environment"].items():
        urdf.loadModelFromString(robot, 0, body, "anchor", box_urdf(body, size), contact_srdf(body, "top", polygon),
                                 SE3(np.eye(3), np.array(centre)))
        if polygon is not None:
            contacts.append(body + "/top")

    problem = Problem(robot)
    graph = Graph("graph", robot, problem)
    graph.maxIterations(40)
    graph.errorThreshold(1e-4)
    factory = ConstraintGraphFactory(graph)
    factory.setGrippers(["left/gripper", "right/gripper"])
    factory.setObjects(["bar"], [["bar/left_end", "bar/right_end"]], [["bar/bottom"] if spec["bar_contact"] else []])
    factory.environmentContacts(contacts)
    # first match decides, as in our YAML: each gripper its own end or nothing; carry also
    # drops the state where nothing holds the bar (it has no support to rest on)
    rules = [] if spec["bar_contact"] else [Rule(["left/gripper", "right/gripper"], ["^$", "^$"], False)]
    rules.append(Rule(["left/gripper", "right/gripper"], ["^(bar/left_end)?$", "^(bar/right_end)?$"], True))
    factory.setRules(rules)
    factory.generate()
    apply_margins(problem, factory, robot, ["left", "right", "bar"], spec["margin"])
    settings = apply_settings(problem, robot)
    graph.initialize()

    def configuration(arms_and_bar):
        left, right, xyz = arms_and_bar
        return project(graph, spec["state"], np.array(list(left) + list(right) + list(xyz) + [0, 0, 0, 1.0]))

    q_init, q_goal = configuration(spec["init"]), configuration(spec["goal"])
    return finish(problem, graph, robot, planner_kind, max_iter, timeout, q_init, q_goal, settings)


def cli() -> None:
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("--problem", choices=sorted(PROBLEMS), required=True)
    common_arguments(ap)
    args = ap.parse_args()
    main("dual_arm_" + args.problem, lambda: build(args.problem, args.planner, args.max_iter, args.timeout), args)


if __name__ == "__main__":
    cli()

"""Re-localization on the constraint graph: which state the world is in, from what the
robot measures.

Given the measured configuration :math:`\\hat q` (the robot's joints as read, each object
where the cameras see it or where the grasp that holds it puts it), every main state
:math:`S` whose grasps the grippers allow is a candidate. :math:`\\hat q` is projected on
:math:`S`'s constraints, :math:`q_S = \\Pi_S(\\hat q)`, and scored by how far the
projection had to move it, relative to what measurement error explains:

.. math::
    s(S) = \\max\\Big(\\max_o \\frac{\\|p_o(q_S) - p_o(\\hat q)\\|}{\\tau_p},\\;
    \\max_o \\frac{\\angle(R_o(q_S), R_o(\\hat q))}{\\tau_\\theta},\\;
    \\frac{\\|q_{S,r} - \\hat q_r\\|_\\infty}{\\tau_q}\\Big)

The state is the candidate of smallest score, if that score is at most 1; its projected
configuration, with the measured poses snapped onto their placements or grasps, is
where a new plan starts. A box lying tipped on a side, fallen off its table or out of
the workspace, is in no state: :class:`NotLocalized`.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
import pinocchio as pin

from manipulation.errors import ExecutionFailed
from manipulation.graph import ConstraintGraph
from manipulation.planning.numerical import GraphConstraints
from manipulation.scene import Scene


@dataclass(frozen=True)
class Tolerance:
    """How far a measurement may be from the state it is in.

    ``position``: 2 cm, a marker pose seen from 0.7 m is within a few millimetres, and a
    box resting on the table after a drop may lean on a finger; ``angle``: 0.2 rad
    (11 deg), more than the tilt error of a marker seen obliquely, far less than a cube
    turned onto its side (90 deg); ``joints``: 0.05 rad, the robot's joints are read
    exactly and only a closed chain moves them."""

    position: float = 0.02  # m
    angle: float = 0.2  # rad
    joints: float = 0.05  # rad or m


@dataclass(frozen=True)
class Candidate:
    state: str
    score: float  # <= 1: within tolerance
    projected: bool  # the projection converged
    worst: str  # what moved most: an object's name or 'joints'
    moved: tuple[float, float]  # how far: (m, rad) for an object, (rad, 0) for the joints


@dataclass(frozen=True)
class Relocalized:
    state: str
    q: np.ndarray  # the measured configuration projected on the state
    candidates: tuple[Candidate, ...]  # every state tried, best first


class NotLocalized(ExecutionFailed):
    """The measured world is in no state of the graph (an object fallen, tipped over,
    out of reach): the goal can no longer be reached from it."""


def relocalize(scene: Scene, graph: ConstraintGraph, constraints: GraphConstraints, q: np.ndarray,
               empty_grippers: frozenset[str] = frozenset(), tolerance: Tolerance = Tolerance()) -> Relocalized:
    """The state the measured configuration ``q`` is in and ``q`` projected on it (module
    docstring). ``empty_grippers``: grippers the sensors say hold nothing (open, or
    closed on air); states where one of them grasps are not candidates."""
    candidates = []
    for state in graph.main_states:
        if any(g in empty_grippers for g, _ in state.grasps):
            continue
        r = constraints.state(state.name).project(q)
        candidate = _score(scene, state.name, q, r.q, r.success, tolerance)
        candidates.append((candidate.score, -state.priority, candidate, r.q))
    candidates.sort(key=lambda c: (c[0], c[1]))
    ranked = tuple(c[2] for c in candidates)
    if not candidates or candidates[0][0] > 1.0:
        raise NotLocalized(_not_localized_message(ranked, tolerance))
    return Relocalized(ranked[0].state, candidates[0][3], ranked)


def _score(scene: Scene, state: str, q: np.ndarray, p: np.ndarray, success: bool, tol: Tolerance) -> Candidate:
    if not success:
        return Candidate(state, np.inf, False, "projection", (np.nan, np.nan))
    worst = ("joints", float(np.max(np.abs(p[scene.robot_slice()] - q[scene.robot_slice()]), initial=0.0)), 0.0)
    score = worst[1] / tol.joints
    for obj in scene.objects:
        a, b = scene.object_pose(q, obj), scene.object_pose(p, obj)
        dp = float(np.linalg.norm(a.translation - b.translation))
        da = float(np.linalg.norm(pin.log3(a.rotation.T @ b.rotation)))
        s = max(dp / tol.position, da / tol.angle)
        if s > score:
            score, worst = s, (obj, dp, da)
    return Candidate(state, score, True, worst[0], worst[1:])


def _not_localized_message(ranked: tuple[Candidate, ...], tol: Tolerance) -> str:
    if not ranked:
        return ("the measured world is in no state of the constraint graph: every state needs a gripper that the "
                "sensors say holds nothing. The goal can no longer be reached.")
    best = ranked[0]
    if not best.projected:
        what = "no state's constraints can be met from it"
    elif best.worst == "joints":
        what = f"the closest, '{best.state}', would move the robot's joints by {best.moved[0]:.3f} rad"
    else:
        what = (f"the closest, '{best.state}', would move '{best.worst}' by {1000 * best.moved[0]:.0f} mm and "
                f"{np.degrees(best.moved[1]):.0f} deg from where it is seen")
    return (f"the measured world is in no state of the constraint graph: {what} (re-localization accepts "
            f"{1000 * tol.position:.0f} mm and {np.degrees(tol.angle):.0f} deg). An object lies where no contact "
            "surface or grasp holds it (fallen off its support, tipped onto a side, out of the workspace): the goal "
            "can no longer be reached from here.")

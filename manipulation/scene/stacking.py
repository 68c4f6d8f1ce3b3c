r"""Stacks: which contact surface an object rests on in a configuration, and the checks of
the problem's stacks and object grippers that need the compiled scene.

An object *rests* on a surface :math:`S` of another body, facing up in the world, when one of its contact polygons
:math:`P` is parallel and opposed to :math:`S` (normals within :data:`REST_ANGLE`), at most
:data:`REST_GAP` from its plane, with :math:`P`'s centre over :math:`S`: the placement
constraint up to the tolerance an init or goal written by hand needs (an object exactly on
its support is 0.1 mm off the placement, whose margin keeps that gap).
"""

from __future__ import annotations

import re
from dataclasses import dataclass

import numpy as np
import pinocchio as pin

from manipulation.errors import ProblemError
from manipulation.scene.frames import ContactSurface
from manipulation.spec.models import Rule

REST_GAP = 1e-3  # m: a polygon this close to a support's plane rests on it
REST_ANGLE = 0.02  # rad between the two normals
MIN_SUPPORT_NORMAL_Z = 0.5  # a support tilted more than 60 degrees holds nothing
FIT_TOLERANCE = 1e-3  # m: how far a vertex may stick out of the support's polygon


@dataclass(frozen=True)
class Resting:
    """Object surface ``surface`` on support ``support`` (``owner`` the support's body);
    ``overhang``: how far the object's polygon sticks out of the support's (m, 0 inside)."""

    surface: str
    support: str
    owner: str
    overhang: float


def _world(data: pin.Data, s: ContactSurface) -> tuple[np.ndarray, np.ndarray]:
    """The polygon's vertices and normal in the world at the frame placements of ``data``."""
    M = data.oMf[s.frame_id]
    return (M.rotation @ s.vertices.T).T + M.translation, M.rotation @ s.normal


def _in_support_frame(vertices: np.ndarray, sv: np.ndarray, sn: np.ndarray) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """``vertices`` and the support's polygon in 2D coordinates of the support's plane,
    and the heights of ``vertices`` above it."""
    # the in-plane axis along the longest edge: repeated vertices make a zero-length one
    edges = np.roll(sv, -1, axis=0) - sv
    edges = edges - np.outer(edges @ sn, sn)
    u = edges[int(np.argmax(np.linalg.norm(edges, axis=1)))]
    u = u / np.linalg.norm(u)
    v = np.cross(sn, u)
    o = sv[0]
    flat = lambda p: np.stack([(p - o) @ u, (p - o) @ v], axis=1)  # noqa: E731
    return flat(vertices), flat(sv), (vertices - o) @ sn


def _outside(points: np.ndarray, polygon: np.ndarray) -> np.ndarray:
    """Per point, how far it lies outside the convex counter-clockwise ``polygon`` (0 inside)."""
    edges = np.roll(polygon, -1, axis=0) - polygon
    length = np.linalg.norm(edges, axis=1)
    keep = length > 0.0  # a repeated vertex makes an edge with no direction: it bounds nothing
    polygon, edges, length = polygon[keep], edges[keep], length[keep]
    normals = np.stack([edges[:, 1], -edges[:, 0]], axis=1) / length[:, None]
    return np.maximum(0.0, ((points[:, None, :] - polygon[None, :, :]) * normals[None]).sum(-1).max(axis=1))


def resting_support(scene, q: np.ndarray, obj: str, supports: tuple[str, ...] | None = None) -> Resting | None:
    """The surface ``obj`` rests on at ``q`` (module docstring), among ``supports`` (every
    surface of another body when ``None``); the one with the smallest gap."""
    best: tuple[float, Resting] | None = None
    data = scene.model.createData()
    pin.framesForwardKinematics(scene.model, data, q)
    own = [s for s in scene.surfaces.values() if s.on_object and s.owner == obj]
    others = [s for s in scene.surfaces.values() if s.owner != obj and (supports is None or s.name in supports)]
    for s in own:
        pv, pn = _world(data, s)
        for t in others:
            tv, tn = _world(data, t)
            if pn @ tn > -np.cos(REST_ANGLE) or tn[2] < MIN_SUPPORT_NORMAL_Z:
                continue  # not opposed, or not facing up: nothing rests on it
            flat, poly, height = _in_support_frame(pv, tv, tn)
            gap = float(abs(height.mean()))
            if gap > REST_GAP or _outside(flat.mean(axis=0)[None], poly)[0] > 1e-9:
                continue
            r = Resting(s.name, t.name, t.owner, float(_outside(flat, poly).max()))
            if best is None or gap < best[0]:
                best = (gap, r)
    return None if best is None else best[1]


def resting_contact(scene, q: np.ndarray, contact) -> bool:
    """Whether a collision ``contact`` (a :class:`~manipulation.scene.collision.Contact`)
    at ``q`` is an object touching the body it rests on: its placement written exactly,
    which the projection on the state lifts by the placement's margin."""
    for a, b in ((contact.owner_a, contact.owner_b), (contact.owner_b, contact.owner_a)):
        if a in scene.objects:
            r = resting_support(scene, q, a)
            if r is not None and r.owner == b:
                return True
    return False


def check_stacks(scene) -> None:
    """Refuse an init where objects rest on each other in a cycle, and a goal that stacks
    an object on a surface too small for its polygon."""
    loaded = scene.loaded
    on = {o: resting_support(scene, scene.q_init, o) for o in scene.objects}
    for start in scene.objects:
        chain, o = [start], start
        while on.get(o) is not None and on[o].owner in scene.objects:
            o = on[o].owner
            if o in chain:
                cycle = chain[chain.index(o):] + [o]
                raise ProblemError(
                    f"{loaded.where('init', 'objects', start)}: the init stacks objects in a cycle "
                    f"({' on '.join(cycle)}): no object of it rests on anything else. Put the bottom object of the "
                    "stack on an environment surface in 'init'.")
            chain.append(o)
    for o in scene.goal_objects:
        r = resting_support(scene, scene.q_goal, o)
        if r is not None and r.owner in scene.objects and r.overhang > FIT_TOLERANCE:
            raise ProblemError(
                f"{loaded.where('goal', 'objects', o)}: the goal stacks '{o}' on '{r.support}', which is too small for "
                f"its contact polygon '{r.surface}' (it sticks out by {r.overhang * 1000:.1f} mm): it would topple. "
                f"Give '{r.owner}' a larger contact surface, '{o}' a smaller one, or centre the goal pose on it.")


def check_object_grippers(scene) -> None:
    """Refuse rules and states that name an object gripper the objects do not carry, or
    that let an object's gripper hold the object's own handle."""
    loaded, problem = scene.loaded, scene.problem
    patterns = [((("rules", i, "gripper"), r.gripper), (("rules", i, "handle"), r.handle), r.allow)
                for i, r in enumerate(problem.rules) if isinstance(r, Rule)]
    for i, st in enumerate(problem.states or ()):
        patterns += [((("states", i, g), g), (("states", i, g), h), True) for g, h in st.items()]
    for (gloc, g), (hloc, h), allow in patterns:
        owner = g.split("/", 1)[0]
        if owner in problem.objects and not any(re.fullmatch(g, name) for name in scene.grippers):
            known = [n for n in scene.grippers if n.startswith(f"{owner}/")]
            raise ProblemError(
                f"{loaded.where(*gloc)}: '{g}' names no gripper of object '{owner}' (its grippers: "
                f"{', '.join(known) or 'none'}). Declare it under objects.{owner}.grippers, or fix the name.")
        if not allow or not re.fullmatch(r"[A-Za-z0-9_.-]+/[A-Za-z0-9_.-]+", g) or g not in scene.grippers:
            continue
        carrier = scene.grippers[g]
        own = [n for n, hd in scene.handles.items() if hd.object == carrier.robot and re.fullmatch(h, n)]
        if carrier.on_object and own and all(scene.handles[n].object == carrier.robot
                                               for n in scene.handles if re.fullmatch(h, n)):
            raise ProblemError(
                f"{loaded.where(*hloc)}: gripper '{g}' is carried by '{carrier.robot}' and would grasp its own handle "
                f"'{own[0]}': an object cannot hold itself. Name a handle of another object.")

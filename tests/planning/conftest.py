"""Fixtures of the planning tests, and a plan checker written from the scene alone
(pinocchio and coal), so that it shares no code with the planners it checks."""

from __future__ import annotations

import numpy as np
import pinocchio as pin
import pytest

from manipulation.graph import compile_graph
from manipulation.scene import CollisionChecker
from tests.bundled import PROBLEMS, scene_of  # noqa: F401  (the planning tests import them from here)


@pytest.fixture
def box_table():
    return scene_of("ur3_box_table")


def _moving_pairs_checker(scene) -> CollisionChecker:
    checker = CollisionChecker(scene)
    geom = scene.geom
    checker.set_active_pairs(np.array([not (geom.geometryObjects[p.first].parentJoint == 0 and geom.geometryObjects[p.second].parentJoint == 0)
                                       for p in geom.collisionPairs]))
    return checker


def dense_problems(scene, plan, samples_per_piece: int = 12) -> list[str]:
    """What is wrong with ``plan``: every piece sampled, the geometry of grasps and
    placements checked directly on frames (no constraint code)."""
    graph = compile_graph(scene)
    model, data = scene.model, scene.model.createData()
    checker = _moving_pairs_checker(scene)
    out = []
    segs = plan.segments
    if pin.distance(model, segs[0].waypoints[0], scene.q_init) > 1e-3:
        out.append("first configuration is not the init")
    if segs[0].from_state != "free" and "free" in {s.name for s in graph.states}:
        out.append(f"starts in {segs[0].from_state}")
    for a, b in zip(segs[:-1], segs[1:]):
        # the same configuration (a quaternion may come with either sign)
        if a.to_state != b.from_state or pin.distance(model, a.waypoints[-1], b.waypoints[0]) > 1e-12:
            out.append(f"{a.transition} -> {b.transition} do not chain")
    for s in segs:
        t = graph.transition(s.transition)
        if (t.source, t.target) != (s.from_state, s.to_state):
            out.append(f"{s.transition} is not an edge {s.from_state} -> {s.to_state}")
        held = {scene.handles[h].object: (scene.grippers[g].frame_id, scene.handles[h]) for g, h in graph.state(t.containing).grasps}
        pin.framesForwardKinematics(model, data, s.waypoints[0])
        start = {o: scene.object_pose(s.waypoints[0], o) for o in scene.objects}
        start_in_gripper = {o: data.oMf[f].inverse() * start[o] for o, (f, _) in held.items()}
        below = {o: p for o in scene.objects if o not in held for p in [_resting_on(scene, data, o)] if p is not None}
        start_on = {o: start[p].inverse() * start[o] for o, p in below.items()}
        for o, (f, h) in held.items():
            err = pin.log6((data.oMf[f]).inverse() * start[o] * h.placement).vector  # handle frame in gripper frame
            if np.max(np.abs(err[np.array(h.mask)])) > 2e-3:
                out.append(f"{s.transition}: {o} is not in its gripper ({np.max(np.abs(err)):.3g})")
        for w0, w1 in zip(s.waypoints[:-1], s.waypoints[1:]):
            for u in np.linspace(0.0, 1.0, samples_per_piece + 1)[1:]:
                q = pin.interpolate(model, w0, w1, u)
                if not checker.is_collision_free(q):
                    out.append(f"{s.transition}: collision {[str(c) for c in checker.contacts(q)]}")
                    return out
                pin.framesForwardKinematics(model, data, q)
                for o in scene.objects:
                    pose = scene.object_pose(q, o)
                    if o in held:
                        err = pin.log6(start_in_gripper[o].inverse() * data.oMf[held[o][0]].inverse() * pose).vector
                        what = "slides in its gripper"
                    elif o in below:  # a stacked object moves with its support
                        err = pin.log6(start_on[o].inverse() * scene.object_pose(q, below[o]).inverse() * pose).vector
                        what = f"moves on {below[o]}, the object it rests on"
                    else:
                        err = pin.log6(start[o].inverse() * pose).vector
                        what = "moves although not held"
                    if np.max(np.abs(err)) > 1e-3:
                        out.append(f"{s.transition}: {o} {what} ({np.max(np.abs(err)):.3g})")
                        return out
    last = segs[-1].waypoints[-1]
    for o in scene.goal_objects:
        if np.max(np.abs(pin.log6(scene.object_pose(scene.q_goal, o).inverse() * scene.object_pose(last, o)).vector)) > 1e-3:
            out.append(f"{o} is not at its goal")
    if scene.goal_robots:
        r = scene.robot_slice()
        if np.max(np.abs(last[r] - scene.q_goal[r])) > 1e-3:
            out.append("robot not at its goal")
    return out


def _resting_on(scene, data, obj: str) -> str | None:
    """The object whose upward contact polygon ``obj``'s downward one lies on (0.5 mm),
    centre over it, at the placements of ``data``; None when it rests on no object."""
    for a in (s for s in scene.surfaces.values() if s.owner == obj):
        Ma = data.oMf[a.frame_id]
        ca, na = Ma.act(a.centre), Ma.rotation @ a.normal
        for b in (s for s in scene.surfaces.values() if s.on_object and s.owner != obj):
            Mb = data.oMf[b.frame_id]
            vb, nb = (Mb.rotation @ b.vertices.T).T + Mb.translation, Mb.rotation @ b.normal
            inside = all(np.cross(v1 - v0, ca - v0) @ nb >= -1e-9 for v0, v1 in zip(vb, np.roll(vb, -1, axis=0)))
            if nb[2] > 0.5 and na @ nb < -0.999 and abs((ca - vb[0]) @ nb) < 5e-4 and inside:
                return b.owner
    return None


def moves_of(scene, result, obj: str) -> dict[str, float]:
    """Per segment of ``result``, how far ``obj``'s coordinates get from their init value."""
    i = scene.objects[obj].idx_q
    return {s.transition: float(np.max(np.abs(s.waypoints[:, i:i + 7] - scene.q_init[i:i + 7]))) for s in result.segments}

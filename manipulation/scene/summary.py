"""What the compiler understood of a problem, as plain data (for ``manip info``)."""

from __future__ import annotations

from typing import Any

import numpy as np

from manipulation.scene.builder import Scene
from manipulation.scene.collision import CollisionChecker
from manipulation.scene.stacking import resting_contact


def _round(x: Any) -> Any:
    return [round(float(v), 6) for v in np.asarray(x).ravel()]


def collision_report(scene: Scene, checker: CollisionChecker | None = None) -> dict[str, list[list[str]]]:
    """Colliding geometry pairs at the init and goal configurations (an object touching
    what it rests on is not one)."""
    checker = checker or CollisionChecker(scene)
    return {which: [[c.geometry_a, c.geometry_b] for c in checker.contacts(q) if not resting_contact(scene, q, c)]
            for which, q in (("init", scene.q_init), ("goal", scene.q_goal))}


def scene_summary(scene: Scene) -> dict[str, Any]:
    """Robots and joints, objects, grippers, handles, surfaces, markers, cameras, the
    configuration layout, the number of collision pairs, init/goal collisions."""
    model = scene.model
    robots = {}
    for r, joints in scene.robots.items():
        robots[r] = {
            "joints": [
                {"name": j, "lower": float(model.lowerPositionLimit[model.joints[model.getJointId(j)].idx_q]),
                 "upper": float(model.upperPositionLimit[model.joints[model.getJointId(j)].idx_q])}
                for j in joints if r not in scene.roots or j != f"{r}/root_joint"
            ],
            "locked": {k: v for k, v in scene.locked.items() if k.startswith(f"{r}/")},
        }
        if r in scene.roots:
            root = scene.roots[r]
            t = root.translation_slots
            robots[r]["root"] = {"name": f"{r}/root_joint", "kind": root.kind, "q": [root.idx_q, root.idx_q + root.nq],
                                 "lower": model.lowerPositionLimit[t].tolist(), "upper": model.upperPositionLimit[t].tolist()}
        if r in scene.balance:
            b = scene.balance[r]
            robots[r]["balance"] = {"feet": list(b.feet), "on": list(b.supports), "mode": b.mode, "com": b.com}
    return {
        "problem": str(scene.loaded.path),
        "name": scene.problem.name,
        "nq": scene.nq,
        "nv": scene.nv,
        "robots": robots,
        "objects": {n: {"q": [o.idx_q, o.idx_q + 7], "mass": o.mass, "movable": scene.problem.objects[n].movable}
                    for n, o in scene.objects.items()},
        "environment": list(scene.problem.environment),
        "grippers": {n: {"link": g.link, "clearance": g.clearance,
                         "hold": g.hold if isinstance(g.hold, str) else {"fingers": list(g.hold.joints)}}
                     for n, g in scene.grippers.items()},
        "handles": {n: {"object": h.object, "clearance": h.clearance, "mask": list(h.mask),
                        "position": _round(h.placement.translation)} for n, h in scene.handles.items()},
        "contact_surfaces": {n: {"owner": s.owner, "on_object": s.on_object, "vertices": len(s.vertices),
                                 "normal": _round(s.normal)} for n, s in scene.surfaces.items()},
        "markers": {n: {"owner": mk.owner, "dictionary": mk.dictionary, "id": mk.marker_id, "size": mk.size}
                    for n, mk in scene.markers.items()},
        "cameras": {n: {"parent": c.parent or "world", "resolution": list(c.resolution), "fovy": c.fovy, "rate": c.rate}
                    for n, c in scene.cameras.items()},
        "layout": [{"name": e.name, "kind": e.kind, "q": [e.idx_q, e.idx_q + e.nq], "nq": e.nq, "variables": e.variables()}
                   for e in scene.layout],
        "collision_pairs": len(scene.geom.collisionPairs),
        "collisions": collision_report(scene),
        "init": _round(scene.q_init),
        "goal": _round(scene.q_goal),
    }

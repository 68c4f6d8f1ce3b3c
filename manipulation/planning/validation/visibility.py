"""The planner's visibility requirements (``planner.visibility``): a waypoint
configuration from which a required camera does not see its marker is rejected, so that
the transitions it starts can be servoed on the marker.

A requirement applies to the waypoint states of the kinds it names, of the grasps of
the object carrying the marker (of every object for a marker on an environment body) by
the grippers of the robot carrying the camera (every gripper for a fixed camera).
"""

from __future__ import annotations

from manipulation.graph import ConstraintGraph
from manipulation.planning.diagnostics import Diagnostics
from manipulation.scene import Scene
from manipulation.scene.visibility import Visibility, VisibilityChecker
from manipulation.spec.models import VisibilityRequirement


class WaypointVisibility:
    """``accepts(state, q)``: whether every camera required at ``state`` sees its marker
    at ``q``; each rejection is counted in ``diagnostics``."""

    def __init__(self, scene: Scene, graph: ConstraintGraph, diagnostics: Diagnostics | None = None) -> None:
        self.diagnostics = diagnostics
        self.required: dict[str, list[VisibilityChecker]] = {}
        grasp_of = _waypoint_grasps(graph)
        for req in scene.problem.planner.visibility:
            checker = VisibilityChecker(scene, req.camera, req.marker, req.max_angle, req.margin, req.min_side)
            for state in _states_of(scene, graph, grasp_of, req):
                self.required.setdefault(state, []).append(checker)

    def first_unseen(self, state: str, q) -> Visibility | None:
        """The first required camera's view that misses its marker at ``q``, if any."""
        for checker in self.required.get(state, ()):
            seen = checker(q)
            if not seen.visible:
                return seen
        return None

    def accepts(self, state: str, q) -> bool:
        unseen = self.first_unseen(state, q)
        if unseen is not None and self.diagnostics is not None:
            self.diagnostics.visibility_rejections[f"'{state}': camera '{unseen.camera}', marker '{unseen.marker}' {unseen.why}"] += 1
        return unseen is None


def _waypoint_grasps(graph: ConstraintGraph) -> dict[str, tuple[str, str]]:
    """Waypoint state -> the (gripper, handle) of the transitions that cross it."""
    out = {}
    for t in graph.transitions:
        if t.grasp is not None and graph.state(t.target).is_waypoint:
            out[t.target] = t.grasp
    return out


def _states_of(scene: Scene, graph: ConstraintGraph, grasp_of: dict[str, tuple[str, str]],
               req: VisibilityRequirement) -> list[str]:
    marker = scene.markers[req.marker]
    on_object = marker.owner in scene.objects
    robot = scene.cameras[req.camera].parent
    robot = robot.split("/", 1)[0] if robot else None
    out = []
    for state, (gripper, handle) in grasp_of.items():
        if graph.state(state).waypoint not in req.waypoints:
            continue
        if on_object and scene.handles[handle].object != marker.owner:
            continue
        if robot is not None and scene.grippers[gripper].robot != robot:
            continue
        out.append(state)
    return sorted(out)

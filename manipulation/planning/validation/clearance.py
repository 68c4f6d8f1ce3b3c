"""Which collision pairs keep the planner's clearance along which transition, as HPP's
security margins per graph edge (``setSecurityMarginForEdge``).

The margin (``planner.security_margin``) holds along the transit and transfer motions,
where the robots move freely and the tracking error of the controllers must not bring a
body into contact: the loops of the graph (motions inside one leaf of a main state) and
the sub-transitions between a main state and the pregrasp or preplace waypoint before
a contact (the planners plan the long motions of a waypoint transition on its first
sub-transition, to the pregrasp or preplace; :func:`is_free_motion`). The other
sub-transitions (approach, grasp, lift, release, retreat) come close to contact by
design: their margin is zero.

On a loop's leaf some pairs keep their relative pose whatever the motion: two bodies
both still (an object placed on its support, the environment, a robot's fixed base),
a held object and the link of the gripper holding it (its fingers included: the finger
joints are locked while planning), or two grippers holding the same object. Their
distance never changes along the leaf, so a margin would only refuse the leaf itself
(a placed object is 1 mm or less from its support): their margin is zero too.

A held object and the body of its gripper (the link carrying a robot's gripper, the
object carrying a magnet) may touch, overlapping by ``GRASP_CONTACT`` at most, where the
grasp holds and on the approach that ends at it and the retreat that starts there (a
negative margin): the handle may put the object against that body (a magnet's sphere on
its cylinder), as a placement puts an object on its support (:func:`grasp_contact_pairs`).
"""

from __future__ import annotations

import numpy as np

from manipulation.graph import ConstraintGraph, Transition
from manipulation.planning.validation.segment import SegmentValidator
from manipulation.scene import Scene

GRASP_CONTACT = 1e-3  # m a held object may overlap its gripper's body (touching, with the solver's slack)


def rigid_groups(scene: Scene, graph: ConstraintGraph, state: str) -> np.ndarray:
    """Per joint of the model, a label such that two joints share it exactly when their
    bodies keep their relative pose on every leaf of ``state``: the world with every
    object ``state`` does not hold (placed objects are still on a leaf), each held object
    with the joint of its gripper's link (union-find, so that an object held by two
    grippers joins both)."""
    parent = np.arange(scene.model.njoints)

    def find(j: int) -> int:
        while parent[j] != j:
            parent[j] = parent[parent[j]]
            j = int(parent[j])
        return j

    def union(a: int, b: int) -> None:
        parent[find(a)] = find(b)

    grasps = graph.state(state).grasps
    held = {scene.handles[h].object for _, h in grasps}
    for name, obj in scene.objects.items():
        if name not in held:
            union(obj.joint_id, 0)
    for g, h in grasps:
        union(scene.objects[scene.handles[h].object].joint_id, int(scene.model.frames[scene.grippers[g].frame_id].parentJoint))
    return np.array([find(j) for j in range(scene.model.njoints)])


def is_free_motion(scene: Scene, graph: ConstraintGraph, t: Transition) -> bool:
    """Whether ``t`` is a transit or transfer: a loop of a main state, or a sub-transition
    between a main state and a waypoint that is *before* the contact of its chain, seen
    from that main state: a pregrasp from a state without the chain's grasp, a preplace
    from a state where the object is not placed. Either way round: the rrt planner's goal
    tree crosses chains backwards (its transit to a pregrasp becomes the last
    sub-transition of a release). A handover has no intersec waypoint: its pregrasp
    leads straight to the state with both grasps, the approach."""
    source, target = graph.state(t.source), graph.state(t.target)
    if t.is_loop:
        return not source.is_waypoint
    if not t.is_sub_transition or t.grasp is None or source.is_waypoint == target.is_waypoint:
        return False
    main, waypoint = (target, source) if source.is_waypoint else (source, target)
    if waypoint.waypoint == "pregrasp":
        return tuple(t.grasp) not in main.grasps
    if waypoint.waypoint == "preplace":
        return scene.handles[t.grasp[1]].object not in main.placed
    return False


def pair_margins(scene: Scene, graph: ConstraintGraph, transition: str, margin: float) -> np.ndarray:
    """Per collision pair of ``scene.geom``, the distance a path along ``transition`` must
    keep: ``margin`` on a transit or transfer (:func:`is_free_motion`) for the pairs that
    move relative to each other on its leaf, zero for the others and on the approach,
    grasp, lift and release moves."""
    pairs = scene.geom.collisionPairs
    t = graph.transition(transition)
    touching = grasp_contact_pairs(scene, graph, t)
    if margin <= 0.0 or not is_free_motion(scene, graph, t):
        return np.where(touching, -GRASP_CONTACT, 0.0)
    groups = rigid_groups(scene, graph, t.containing)
    joints = [go.parentJoint for go in scene.geom.geometryObjects]
    rigid = np.array([groups[joints[p.first]] == groups[joints[p.second]] for p in pairs], dtype=bool)
    return np.where(touching, -GRASP_CONTACT, np.where(rigid, 0.0, float(margin)))


def grasp_contact_pairs(scene: Scene, graph: ConstraintGraph, t: Transition) -> np.ndarray:
    """Per collision pair, whether it joins an object to the body of a gripper that holds
    it at an end of ``t`` (the link carrying a robot's gripper, the object carrying a
    magnet): they may touch at the grasp, as a placed object its support, so the pair
    may overlap by ``GRASP_CONTACT`` there (a negative margin). At both ends: the approach
    ends at the grasp, the retreat starts there. A handle that sinks the gripper's body
    deeper into the object is still a collision."""
    joints = _held_joint_pairs(scene, set(graph.state(t.source).grasps) | set(graph.state(t.target).grasps))
    parents = [go.parentJoint for go in scene.geom.geometryObjects]
    return np.array([tuple(sorted((parents[p.first], parents[p.second]))) in joints for p in scene.geom.collisionPairs], dtype=bool)


def is_grasp_contact(scene: Scene, grasps, contact, checker, q: np.ndarray) -> bool:
    """Whether ``contact`` (a :class:`~manipulation.scene.collision.Contact` at ``q``)
    joins an object to the body of a gripper that holds it in ``grasps``, overlapping it
    by ``GRASP_CONTACT`` at most (``checker`` measures it): no collision."""
    geom = scene.geom
    a = geom.geometryObjects[geom.getGeometryId(contact.geometry_a)].parentJoint
    b = geom.geometryObjects[geom.getGeometryId(contact.geometry_b)].parentJoint
    if tuple(sorted((a, b))) not in _held_joint_pairs(scene, grasps):
        return False
    return checker.pair_distance(q, contact.geometry_a, contact.geometry_b) >= -GRASP_CONTACT


def _held_joint_pairs(scene: Scene, grasps) -> set[tuple[int, int]]:
    """(object joint, gripper body joint), sorted, of every grasp of ``grasps``."""
    return {tuple(sorted((scene.objects[scene.handles[h].object].joint_id,
                          int(scene.model.frames[scene.grippers[g].frame_id].parentJoint)))) for g, h in grasps}


class MarginViews:
    """Per transition, the view of ``validator`` that keeps ``planner.security_margin``
    between the bodies that move relative to each other on it (:func:`pair_margins`;
    ``validator`` itself where no pair keeps one), built once per transition."""

    def __init__(self, scene: Scene, graph: ConstraintGraph, validator: SegmentValidator) -> None:
        self.scene, self.graph, self.validator = scene, graph, validator
        self._views: dict[str, SegmentValidator] = {}

    def __call__(self, transition: str) -> SegmentValidator:
        if transition not in self._views:
            margins = pair_margins(self.scene, self.graph, transition, self.scene.problem.planner.security_margin)
            self._views[transition] = self.validator.with_margin(margins)
        return self._views[transition]


def with_security_margin(scene: Scene, margin: float) -> Scene:
    """``scene`` with its problem's ``planner.security_margin`` replaced by ``margin``."""
    return scene.with_planner_settings(security_margin=float(margin))

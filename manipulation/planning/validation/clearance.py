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
object carrying a magnet) may touch at the grasp: the handle may put the object against
that body (a pad pressed on a box, a magnet's sphere on its cylinder), as a placement
puts an object on its support. Whether they do is a matter of geometry alone (the grasp
fixes the object's pose in the gripper), found once per grasp
(:func:`touches_at_grasp`). For such a grasp the pair is not checked where the grasp
holds, nor on the approach that ends at it and the retreat that starts there
(:func:`grasp_contact_margins`); for a grasp that leaves them apart it is checked as any
other pair, so that a retreat cannot sweep the gripper through the object it let go of.
"""

from __future__ import annotations

import functools
from collections.abc import Callable

import numpy as np
import pinocchio as pin

from manipulation.graph import ConstraintGraph, Transition
from manipulation.planning.validation.segment import SegmentValidator, rigid_clusters
from manipulation.scene import Scene


def rigid_groups(scene: Scene, graph: ConstraintGraph, state: str) -> np.ndarray:
    """Per joint of the model, a label such that two joints share it exactly when their
    bodies keep their relative pose on every leaf of ``state``: the world with every
    object ``state`` does not hold (placed objects are still on a leaf), each held object
    with the joint of its gripper's link (``segment.rigid_clusters``, so that an object
    held by two grippers joins both)."""
    grasps = graph.state(state).grasps
    held = {scene.handles[h].object for _, h in grasps}
    pairs = [(obj.joint_id, 0) for name, obj in scene.objects.items() if name not in held]
    pairs += [(scene.objects[scene.handles[h].object].joint_id, int(scene.model.frames[scene.grippers[g].frame_id].parentJoint))
              for g, h in grasps]
    labels = np.arange(scene.model.njoints)
    for cluster in rigid_clusters(pairs):
        labels[sorted(cluster)] = min(cluster)
    return labels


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


def pair_margins(scene: Scene, graph: ConstraintGraph, transition: str, margin: float,
                 touches: Callable[[str, str], bool] | None = None) -> np.ndarray:
    """Per collision pair of ``scene.geom``, the distance a path along ``transition`` must
    keep: ``margin`` on a transit or transfer (:func:`is_free_motion`) for the pairs that
    move relative to each other on its leaf, zero for the others and on the approach,
    grasp, lift and release moves; ``touches``: as :func:`grasp_contact_margins`'s."""
    pairs = scene.geom.collisionPairs
    t = graph.transition(transition)
    touching = grasp_contact_margins(scene, graph, t, touches)
    if margin <= 0.0 or not is_free_motion(scene, graph, t):
        return np.where(np.isnan(touching), 0.0, touching)
    groups = rigid_groups(scene, graph, t.containing)
    joints = [go.parentJoint for go in scene.geom.geometryObjects]
    rigid = np.array([groups[joints[p.first]] == groups[joints[p.second]] for p in pairs], dtype=bool)
    return np.where(np.isnan(touching), np.where(rigid, 0.0, float(margin)), touching)


def grasp_contact_margins(scene: Scene, graph: ConstraintGraph, t: Transition,
                          touches: Callable[[str, str], bool] | None = None) -> np.ndarray:
    """Per collision pair, ``-inf`` (not checked, HPP's constrained relative motion) for an
    object and the body of a gripper that holds it at an end of ``t`` (the link carrying
    a robot's gripper, the object carrying a magnet) when the grasp puts them in contact
    (``touches(gripper, handle)``, :func:`touches_at_grasp` by default; a
    :class:`GraspContacts` answers each grasp once): at both ends, since the approach
    ends at the grasp and the retreat starts there; NaN for every other pair (module
    docstring)."""
    touches = touches or functools.partial(touches_at_grasp, scene)
    held = set(graph.state(t.source).grasps) | set(graph.state(t.target).grasps)
    joints = _held_joint_pairs(scene, [g for g in held if touches(*g)])
    parents = [go.parentJoint for go in scene.geom.geometryObjects]
    keys = [tuple(sorted((parents[p.first], parents[p.second]))) for p in scene.geom.collisionPairs]
    return np.array([-np.inf if k in joints else np.nan for k in keys])


class GraspContacts:
    """:func:`touches_at_grasp` of a scene, computed once per grasp (a few ms each on a
    humanoid, asked for at every transition holding the grasp)."""

    def __init__(self, scene: Scene) -> None:
        self.scene = scene
        self._known: dict[tuple[str, str], bool] = {}

    def __call__(self, gripper: str, handle: str) -> bool:
        if (gripper, handle) not in self._known:
            self._known[gripper, handle] = touches_at_grasp(self.scene, gripper, handle)
        return self._known[gripper, handle]


def touches_at_grasp(scene: Scene, gripper: str, handle: str) -> bool:
    """Whether the grasp of ``handle`` by ``gripper`` puts the handle's object in contact
    with the gripper's body: the object placed where the grasp has it (the handle's frame
    on the gripper's, the carriers as at the init), their collision pairs tested."""
    model, geom = scene.model, scene.geom
    g, h = scene.grippers[gripper], scene.handles[handle]
    obj = scene.objects[h.object]
    q = scene.q_init.copy()
    data = model.createData()
    pin.framesForwardKinematics(model, data, q)
    q[obj.idx_q:obj.idx_q + 7] = pin.SE3ToXYZQUAT(data.oMf[g.frame_id] * h.placement.inverse())
    gdata = pin.GeometryData(geom)
    pin.updateGeometryPlacements(model, data, geom, gdata, q)
    body = int(model.frames[g.frame_id].parentJoint)
    pairs = _held_joint_pairs(scene, [(gripper, handle)])
    parents = [go.parentJoint for go in geom.geometryObjects]
    return any(pin.computeCollision(geom, gdata, k) for k, p in enumerate(geom.collisionPairs)
               if tuple(sorted((parents[p.first], parents[p.second]))) in pairs and body != obj.joint_id)


def is_grasp_contact(scene: Scene, grasps, contact) -> bool:
    """Whether ``contact`` (a :class:`~manipulation.scene.collision.Contact`) joins an
    object to the body of a gripper that holds it in ``grasps`` (not a collision)."""
    geom = scene.geom
    a = geom.geometryObjects[geom.getGeometryId(contact.geometry_a)].parentJoint
    b = geom.geometryObjects[geom.getGeometryId(contact.geometry_b)].parentJoint
    return tuple(sorted((a, b))) in _held_joint_pairs(scene, grasps)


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
        self.touches = GraspContacts(scene)
        self._views: dict[str, SegmentValidator] = {}

    def __call__(self, transition: str) -> SegmentValidator:
        if transition not in self._views:
            margins = pair_margins(self.scene, self.graph, transition, self.scene.problem.planner.security_margin,
                                   self.touches)
            self._views[transition] = self.validator.with_margin(margins)
        return self._views[transition]


def with_security_margin(scene: Scene, margin: float) -> Scene:
    """``scene`` with its problem's ``planner.security_margin`` replaced by ``margin``."""
    return scene.with_planner_settings(security_margin=float(margin))

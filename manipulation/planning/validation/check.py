"""Re-validation of a plan against its problem, independent of the planners: every
segment sampled densely (no body point moves more than ``collision_step`` between two
samples, ``validation.py``'s bound), and at every sample

- no collision, and on a transit or transfer segment every pair of bodies that move
  relative to each other at least ``planner.security_margin`` apart (``clearance.py``:
  the planners keep it there);
- the segment's path constraints hold on the leaf through its first waypoint (residual
  at most ``tolerance``);
- every object that no gripper holds in the segment's state stays where it was at the
  segment's start, a held object keeps its pose in its gripper, and an object resting
  on another one at the start keeps its pose on it (it moves with its support);

and across segments: transitions chain in the graph (each starts in the state the
previous one ended in, where the previous one ended), the first configuration is the
init, the last one reaches the goal, and a segment ending in a waypoint state that
``planner.visibility`` names ends where the camera sees the marker.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
import pinocchio as pin

from manipulation.graph import ConstraintGraph, compile_graph
from manipulation.planning.validation.clearance import MarginViews, grasp_contact_margins
from manipulation.planning.numerical import GraphConstraints
from manipulation.planning.plan_file import Plan, outside_limits
from manipulation.planning.validation.segment import SegmentValidator
from manipulation.planning.validation.visibility import WaypointVisibility
from manipulation.scene import Scene
from manipulation.scene.stacking import resting_support

POSE_TOLERANCE = 1e-3  # m / rad: how still a still object is, how rigid a grasp is
START_TOLERANCE = 1e-3


@dataclass(frozen=True)
class Failure:
    segment: int  # index in the plan (-1: the plan as a whole)
    transition: str
    where: float  # waypoint index + fraction to the next
    what: str

    def __str__(self) -> str:
        at = f"segment {self.segment} ('{self.transition}') at waypoint {self.where:.3f}: " if self.segment >= 0 else ""
        return at + self.what


class PlanChecker:
    def __init__(self, scene: Scene, graph: ConstraintGraph | None = None, tolerance: float | None = None) -> None:
        self.scene = scene
        self.graph = graph or compile_graph(scene)
        self.constraints = GraphConstraints.of(scene, self.graph)
        self.validator = SegmentValidator(scene, scene.problem.planner.collision_step)
        self._with_margin = MarginViews(scene, self.graph, self.validator)
        self._grasp_contacts: dict[str, np.ndarray] = {}
        self.tolerance = 2 * scene.problem.planner.error_threshold if tolerance is None else tolerance
        self.data = scene.model.createData()

    def failures(self, plan: Plan, first_only: bool = True) -> list[Failure]:
        """Everything wrong with ``plan`` (the first failure per segment)."""
        out = self._plan_level(plan)
        for k, seg in enumerate(plan.segments):
            f = self._segment(k, seg)
            if f is not None:
                out.append(f)
                if first_only:
                    break
        return out

    def _plan_level(self, plan: Plan) -> list[Failure]:
        scene, out = self.scene, []
        if list(plan.layout) != scene.variable_names():
            return [Failure(-1, "", 0, f"the plan's layout ({len(plan.layout)} variables) is not the problem's "
                                       f"({len(scene.variable_names())}): it was planned for another problem")]
        if not plan.segments:
            return [Failure(-1, "", 0, "the plan has no segment")]
        q0 = plan.segments[0].waypoints[0]
        if pin.distance(scene.model, q0, scene.q_init) > START_TOLERANCE:
            out.append(Failure(-1, "", 0, f"the first configuration is {pin.distance(scene.model, q0, scene.q_init):.3g} away from the init"))
        for k, seg in enumerate(plan.segments):
            beyond = next(((i, m) for i, q in enumerate(seg.waypoints) if (m := outside_limits(scene, q))), None)
            if beyond is not None:
                out.append(Failure(k, seg.transition, beyond[0], beyond[1]))
            if not self.graph.has_state(seg.from_state) or not self.graph.has_state(seg.to_state):
                out.append(Failure(k, seg.transition, 0, "names a state the graph does not have"))
                continue
            t = self.graph.transition(seg.transition) if seg.transition in {x.name for x in self.graph.transitions} else None
            if t is None or (t.source, t.target) != (seg.from_state, seg.to_state):
                out.append(Failure(k, seg.transition, 0, "is not a transition of the graph from its from_state to its to_state"))
            if k > 0:
                prev = plan.segments[k - 1]
                if prev.to_state != seg.from_state:
                    out.append(Failure(k, seg.transition, 0, f"starts in '{seg.from_state}', the previous segment ended in '{prev.to_state}'"))
                gap = pin.distance(scene.model, prev.waypoints[-1], seg.waypoints[0])
                if gap > 1e-9:
                    out.append(Failure(k, seg.transition, 0, f"starts {gap:.3g} away from where the previous segment ended (a jump)"))
        visibility = WaypointVisibility(scene, self.graph)
        for k, seg in enumerate(plan.segments):
            unseen = visibility.first_unseen(seg.to_state, seg.waypoints[-1])
            if unseen is not None:
                out.append(Failure(k, seg.transition, len(seg.waypoints) - 1, f"ends where planner.visibility wants a view of the marker: {unseen}"))
        last = plan.segments[-1].waypoints[-1]
        miss = _goal_miss(scene, last)
        if miss > START_TOLERANCE:
            out.append(Failure(-1, "", 0, f"the last configuration misses the goal by {miss:.3g}"))
        return out

    def _segment(self, k: int, seg) -> Failure | None:
        scene, gc = self.scene, self.constraints
        w = seg.waypoints
        try:
            cs = gc.path(seg.transition, w[0])
        except Exception:
            return Failure(k, seg.transition, 0, "is not a transition of the graph")
        state = self.graph.state(self.graph.transition(seg.transition).containing)
        held = {scene.handles[h].object: scene.grippers[g].frame_id for g, h in state.grasps}
        held.update(self._stacked(w[0], held))
        reference = self._object_reference(w[0], held)
        end_state = gc.state(seg.to_state)
        end_state.set_rhs_from(w[-1])
        if end_state.residual(w[-1]) > self.tolerance:
            return Failure(k, seg.transition, len(w) - 1, f"ends outside its state '{seg.to_state}' (residual {end_state.residual(w[-1]):.3g})")
        for i in range(len(w)):
            pieces = [(i, 0.0, w[i])] if i == len(w) - 1 else [
                (i, s, pin.interpolate(scene.model, w[i], w[i + 1], s))
                for s in np.arange(self.validator.intervals(w[i], w[i + 1])) / self.validator.intervals(w[i], w[i + 1])]
            for idx, s, q in pieces:
                f = self._sample(k, seg.transition, idx + s, q, cs, held, reference)
                if f is not None:
                    return f
        return None

    def _touching_at_grasp(self, transition: str, contact) -> bool:
        """Whether ``contact`` joins a held object to its gripper's body where the grasp
        puts them in contact, at an end of ``transition`` (not a collision:
        ``clearance.grasp_contact_margins``)."""
        if transition not in self._grasp_contacts:
            self._grasp_contacts[transition] = grasp_contact_margins(self.scene, self.graph, self.graph.transition(transition),
                                                                     self._with_margin.touches)
        geom = self.scene.geom
        ia, ib = geom.getGeometryId(contact.geometry_a), geom.getGeometryId(contact.geometry_b)
        k = geom.findCollisionPair(pin.CollisionPair(min(ia, ib), max(ia, ib)))
        return bool(self._grasp_contacts[transition][k] == -np.inf)

    def _sample(self, k, transition, where, q, cs, held, reference) -> Failure | None:
        if not self.validator.is_free(q):
            contacts = [c for c in self.validator.checker.contacts(q) if not self._touching_at_grasp(transition, c)]
            if contacts:
                return Failure(k, transition, where, "collision: " + "; ".join(str(c) for c in contacts))
        view = self._with_margin(transition)
        short = view.closest_pair(q) if view is not self.validator else None
        if short is not None:
            pair, d = short
            margin = self.scene.problem.planner.security_margin
            return Failure(k, transition, where, f"closer than the security margin ({margin:g} m): {pair} {d:.3g} m apart")
        r = cs.residual(q)
        if r > self.tolerance:
            return Failure(k, transition, where, f"leaves its leaf: residual {r:.3g} above {self.tolerance:.3g}")
        for obj, pose in self._object_reference(q, held).items():
            moved = np.max(np.abs(pin.log6(reference[obj].inverse() * pose).vector))
            if moved > POSE_TOLERANCE:
                what = ("moves although no gripper holds it" if obj not in held else
                        "moves in its gripper" if held[obj] in self._gripper_frames else "moves on the object it rests on")
                return Failure(k, transition, where, f"object '{obj}' {what} ({moved:.3g})")
        return None

    @property
    def _gripper_frames(self) -> set[int]:
        return {g.frame_id for g in self.scene.grippers.values()}

    def _stacked(self, q: np.ndarray, held: dict[str, int]) -> dict[str, int]:
        """The objects no gripper holds that rest on another object at ``q`` (a stack),
        with the frame of that object: they must keep their pose on it (and move with it)."""
        out = {}
        for obj in self.scene.objects:
            r = None if obj in held else resting_support(self.scene, q, obj)
            if r is not None and r.owner in self.scene.objects:
                out[obj] = self.scene.objects[r.owner].frame_id
        return out

    def _object_reference(self, q: np.ndarray, held: dict[str, int]) -> dict[str, pin.SE3]:
        """Each object's pose: in the world when free, in its gripper's frame when held, in
        its support's frame when stacked on another object."""
        pin.framesForwardKinematics(self.scene.model, self.data, q)
        out = {}
        for name in self.scene.objects:
            pose = self.scene.object_pose(q, name)
            out[name] = self.data.oMf[held[name]].inverse() * pose if name in held else pose
        return out


def _goal_miss(scene: Scene, q: np.ndarray) -> float:
    miss = 0.0
    for o in scene.goal_objects:
        d = pin.log6(scene.object_pose(scene.q_goal, o).inverse() * scene.object_pose(q, o)).vector
        miss = max(miss, float(np.max(np.abs(d))))
    r = scene.robot_slice()
    if scene.goal_configures_robots:
        miss = max(miss, float(np.max(np.abs(q[r] - scene.q_goal[r]))))
    return miss

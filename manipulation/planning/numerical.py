r"""The numerical constraints of the graph's states and transitions, as the planners use
them: a projector per state, and per transition the set its paths satisfy, the leaf
(right-hand sides) taken from the configuration a path starts at.

Each symbolic constraint becomes an explicit one wherever it can (HPP's solver by
substitution), so that most leaves are explicit in the robot joints:

==========================================  ===============================================
symbolic                                    numerical
==========================================  ===============================================
``Grasp`` (+ its ``GraspComplement``)       :class:`ExplicitRelativePose`: the object follows
                                            the gripper; rows of the mask equal to zero, the
                                            free rows (symmetric handle) parameterizable
``Placement`` (+ ``PlacementComplement``)   :class:`ExplicitPlacement`: (pair, x, y, yaw)
``PreGrasp``, ``PrePlacement``              implicit, equal to zero
``Fixed``                                   :class:`ExplicitLockedJoint` on the object's
                                            free-flyer, parameterizable
==========================================  ===============================================

A parameterizable constraint that is not in a transition's leaf is re-taken from the
configuration being projected (``rhs_from_input``): a state is the union of its leaves.
When two explicit constraints write one object (grasped and placed: the intersec
waypoint), the set solves the second through its implicit form, on the robot joints.
"""

from __future__ import annotations

from collections.abc import Iterable
from dataclasses import dataclass, field

import numpy as np

from manipulation.constraints import (
    Comparison,
    ConstraintSet,
    ConvexPolygon,
    ExplicitLockedJoint,
    ExplicitPlacement,
    ExplicitRelativePose,
    Implicit,
    RelativeTransformation,
    SolverSettings,
    pregrasp,
    preplacement,
)
from manipulation.graph import (
    Balance,
    ConstraintGraph,
    Fixed,
    Grasp,
    GraspComplement,
    Placement,
    PlacementComplement,
    PreGrasp,
    PrePlacement,
)
from manipulation.graph.symbols import Constraint
from manipulation.planning.balance import balance_implicit
from manipulation.scene import Scene


@dataclass
class GraphConstraints:
    """Constraint sets of the states and transitions of ``graph`` (built once per shape,
    copied per leaf)."""

    scene: Scene
    graph: ConstraintGraph
    settings: SolverSettings
    _cache: dict[tuple, ConstraintSet] = field(default_factory=dict)
    _numerical: dict[Constraint, object] = field(default_factory=dict)

    @classmethod
    def of(cls, scene: Scene, graph: ConstraintGraph) -> "GraphConstraints":
        p = scene.problem.planner
        return cls(scene, graph, SolverSettings(error_threshold=p.error_threshold, max_iterations=p.max_projection_iterations))

    def state(self, name: str) -> ConstraintSet:
        """The projector on a state (every parameterizable rhs taken from the input)."""
        return self.waypoint(name)

    def path(self, transition: str, q: np.ndarray) -> ConstraintSet:
        """What a path along ``transition`` starting at ``q`` satisfies: the leaf through ``q``."""
        return self.waypoint(None, transition, q)

    def target(self, transition: str, q: np.ndarray) -> ConstraintSet:
        """Where a path along ``transition`` from ``q`` may end: its target state on the
        leaf through ``q``."""
        return self.waypoint(self.graph.transition(transition).target, transition, q)

    def waypoint(self, state: str | None, transition: str | None = None, leaf_q: np.ndarray | None = None,
                 fixed: dict[str, np.ndarray] | None = None, first: str | None = None) -> ConstraintSet:
        """``state`` intersected with the paths of ``transition`` on the leaf through
        ``leaf_q``; ``fixed`` maps more parameterizable constraints (numerical names) to
        the configuration their rhs is taken from; ``first`` names the explicit
        constraint solved first when two write the same object."""
        fixed = fixed or {}
        cs = self._shape(state, transition, tuple(sorted(fixed)), first).copy()
        if transition and leaf_q is not None:
            names = self._leaf_names(transition, cs)
            if names:
                cs.set_rhs_from(leaf_q, names)
        for name, q in fixed.items():
            cs.set_rhs_from(q, [name])
        return cs

    def _shape(self, state: str | None, transition: str | None, fixed: tuple[str, ...], first: str | None) -> ConstraintSet:
        """The set of :meth:`waypoint` before its right-hand sides are set (built once)."""
        key = (state, transition, fixed, first)
        if key not in self._cache:
            constraints = list(self.graph.state(state).constraints) if state else []
            leaf: list = []
            if transition:
                t = self.graph.transition(transition)
                constraints += list(t.path)
                leaf = list(t.leaf)
            self._cache[key] = self._build(constraints, leaf, set(fixed), first, name=f"{state} / {transition}")
        return self._cache[key]

    def _leaf_names(self, transition: str, cs: ConstraintSet) -> list[str]:
        names = {_numerical_name(c, cs.names) for c in self.graph.transition(transition).leaf}
        return sorted(names & set(cs.names))

    def _build(self, constraints: Iterable[Constraint], leaf: Iterable[Constraint], fixed: set[str],
               first: str | None, name: str) -> ConstraintSet:
        constraints = _unique(constraints)
        grasped = {(c.gripper, c.handle) for c in constraints if isinstance(c, Grasp)}
        explicit, implicit = [], []
        for c in constraints:
            if isinstance(c, (Grasp, Placement, Fixed)):
                explicit.append(self._numerical_of(c))
            elif isinstance(c, (PreGrasp, PrePlacement, Balance)) or (isinstance(c, GraspComplement) and (c.gripper, c.handle) not in grasped):
                implicit.append(self._numerical_of(c))
        # a fixed part is written by its lock, not by the tool on it: the grasp of one of
        # its handles is then solved on the robot joints and the part does not move at all
        explicit.sort(key=lambda e: not isinstance(e, ExplicitLockedJoint))
        if first is not None:
            explicit.sort(key=lambda e: e.name != first)
        names = [e.name for e in explicit] + [i.name for i in implicit]
        leaf_names = {_numerical_name(c, names) for c in leaf} | fixed
        parameterizable = {e.name for e in explicit if e.parameterizable} | {i.name for i in implicit if i.parameterizable}
        return ConstraintSet(self.scene.model, implicit, explicit, self.settings,
                             rhs_from_input=sorted(parameterizable - leaf_names), name=name)

    def warm_up(self) -> None:
        """Build the sets of every state and transition now (as HPP builds its graph's
        constraints before solving), so that planning only copies them."""
        for state in self.graph.states:
            self._shape(state.name, None, (), None)
            for place, grasp in _placed_and_grasped(self.scene, state.constraints):
                # a release's anchor: the placement fixed, solved first, the grasp kept
                self._shape(state.name, None, tuple(sorted((place, grasp))), place)
        for t in self.graph.transitions:
            if t.path:
                self._shape(None, t.name, (), None)
                self._shape(t.target, t.name, (), None)
                if self.graph.state(t.source).is_waypoint:
                    # a waypoint solved backwards, on the leaf of the transition leaving it
                    self._shape(t.source, t.name, (), None)

    def _numerical_of(self, c: Constraint):
        """The numerical constraint of ``c``, built once (they hold no right-hand side)."""
        if c not in self._numerical:
            build = {Grasp: self._grasp, Placement: self._placement, PreGrasp: self._pregrasp,
                     PrePlacement: self._preplacement, GraspComplement: self._grasp_complement,
                     Fixed: self._fixed,
                     Balance: lambda b: balance_implicit(self.scene, b)}[type(c)]
            self._numerical[c] = build(c)
        return self._numerical[c]

    def _grasp(self, c: Grasp) -> ExplicitRelativePose:
        s = self.scene
        comparison = [Comparison.EQUAL_TO_ZERO if m else Comparison.EQUALITY for m in c.mask]
        return ExplicitRelativePose(s.model, s.grippers[c.gripper].frame_id, s.handles[c.handle].frame_id,
                                    comparison=comparison, name=c.name)

    def _grasp_complement(self, c: GraspComplement) -> Implicit:
        s = self.scene
        f = RelativeTransformation(s.model, s.grippers[c.gripper].frame_id, s.handles[c.handle].frame_id, mask=c.mask, name=c.name)
        return Implicit.equality(f, name=c.name)

    def _placement(self, c: Placement | PlacementComplement) -> ExplicitPlacement:
        obj, env = self._polygons(c)
        return ExplicitPlacement(self.scene.model, obj, env, name=f"place_{c.object}")

    def _fixed(self, c: Fixed) -> ExplicitLockedJoint:
        o = self.scene.objects[c.object]
        value = self.scene.q_init[o.idx_q:o.idx_q + 7]
        return ExplicitLockedJoint(self.scene.model, o.joint_id, value, parameterizable=True, name=c.name)

    def _pregrasp(self, c: PreGrasp) -> Implicit:
        s = self.scene
        f = pregrasp(s.model, s.grippers[c.gripper].frame_id, s.handles[c.handle].frame_id, c.clearance, mask=c.mask, name=c.name)
        return Implicit.equal_to_zero(f, name=c.name)

    def _preplacement(self, c: PrePlacement) -> Implicit:
        obj, env = self._polygons(c)
        f = preplacement(self.scene.model, obj, env, c.distance, name=c.name)
        return Implicit.equal_to_zero(f, name=c.name)

    def _polygons(self, c) -> tuple[list[ConvexPolygon], list[ConvexPolygon]]:
        s = self.scene

        def polygon(name: str) -> ConvexPolygon:
            surf = s.surfaces[name]
            return ConvexPolygon(surf.frame_id, surf.vertices, surf.normal, name)

        return [polygon(n) for n in c.surfaces], [polygon(n) for n in c.supports]


def _numerical_name(c: Constraint, names: Iterable[str]) -> str:
    """The name of the numerical constraint that carries ``c``: a complement is merged
    into its grasp or placement when the set has it."""
    names = set(names)
    if isinstance(c, GraspComplement):
        merged = f"{c.gripper} grasps {c.handle}"
        return merged if merged in names else c.name
    if isinstance(c, PlacementComplement):
        return f"place_{c.object}"
    return c.name


def _placed_and_grasped(scene: Scene, constraints: Iterable[Constraint]) -> list[tuple[str, str]]:
    """``(placement, grasp)`` numerical names of each object both placed and grasped."""
    constraints = list(constraints)
    placed = {c.object for c in constraints if isinstance(c, Placement)}
    return [(f"place_{o}", c.name) for c in constraints if isinstance(c, Grasp)
            for o in [scene.handles[c.handle].object] if o in placed]


def _unique(constraints: Iterable[Constraint]) -> list[Constraint]:
    seen, out = set(), []
    for c in constraints:
        if c not in seen:
            seen.add(c)
            out.append(c)
    return out

r"""A leaf seen through the coordinates a planner moves: the robot joints that the leaf's
explicit constraints leave free.

When every constraint of a leaf is explicit (an object held by one gripper follows it,
an object placed stays put), the leaf is the graph of a map from the free robot joints
:math:`x` to the full configuration, :math:`q = \mathrm{lift}(x)`: the leaf *is* the
joint box of :math:`x`, and planning there needs no projection. A straight move in
:math:`x` lifts to a curve in :math:`q`; the plan file stores straight pieces in
:math:`q`, so a move is cut (:meth:`ReducedLeaf.lifted_path`) until the straight piece
between two lifted samples stays on the leaf: the midpoint of every piece is within
``tolerance`` of the lifted midpoint (the deviation of a chord from a smooth curve is
largest near its middle and shrinks as the square of the piece's length).
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
import pinocchio as pin

from manipulation.constraints import ConstraintSet


def free_slots(constraints: ConstraintSet) -> np.ndarray | None:
    """Configuration slots of the free tangent columns when each is a 1-dof joint whose
    coordinate is its tangent (revolute, prismatic); ``None`` otherwise."""
    model = constraints.model
    by_column = {}
    for j in model.joints[1:]:
        if j.nq == 1 and j.nv == 1:
            by_column[j.idx_v] = j.idx_q
    cols = constraints.free_columns
    if not all(c in by_column for c in cols):
        return None
    return np.array([by_column[c] for c in cols], dtype=int)


@dataclass
class ReducedLeaf:
    """An explicit leaf and its free coordinates ``slots`` (see the module docstring).
    ``template`` supplies the slots that no constraint writes and that are not free."""

    constraints: ConstraintSet
    slots: np.ndarray
    template: np.ndarray
    tolerance: float = 2.5e-5

    @classmethod
    def of(cls, constraints: ConstraintSet, template: np.ndarray, tolerance: float = 2.5e-5) -> "ReducedLeaf | None":
        """The reduced view of ``constraints`` if it is explicit in 1-dof joints."""
        if constraints.implicit:
            return None
        slots = free_slots(constraints)
        if slots is None:
            return None
        return cls(constraints, slots, np.array(template, dtype=float), tolerance)

    @property
    def model(self) -> pin.Model:
        return self.constraints.model

    @property
    def lower(self) -> np.ndarray:
        return self.model.lowerPositionLimit[self.slots]

    @property
    def upper(self) -> np.ndarray:
        return self.model.upperPositionLimit[self.slots]

    def coordinates(self, q: np.ndarray) -> np.ndarray:
        return np.asarray(q, dtype=float)[self.slots].copy()

    def lift(self, x: np.ndarray) -> np.ndarray:
        q = self.template.copy()
        q[self.slots] = x
        return self.constraints.apply_explicit(q)

    def lifted_path(self, x0: np.ndarray, x1: np.ndarray) -> np.ndarray:
        """Lifted samples of the straight move ``x0 -> x1`` (both ends included), evenly
        spaced so that every chord is within ``tolerance`` of the leaf at its midpoint:
        a chord's deviation shrinks as the square of its length, so ``n`` pieces are
        ``sqrt(d / tolerance)`` with ``d`` the deviation of the whole move's chord (with
        a margin of 1.25 for a curvature that varies along the move)."""
        q0, q1 = self.lift(x0), self.lift(x1)
        chord = pin.interpolate(self.model, q0, q1, 0.5)
        deviation = _max_abs(pin.difference(self.model, chord, self.lift(0.5 * (x0 + x1))))
        if deviation <= self.tolerance:
            return np.array([q0, q1])
        n = int(np.ceil(1.25 * np.sqrt(deviation / self.tolerance)))
        inner = [self.lift(x0 + (x1 - x0) * (i / n)) for i in range(1, n)]
        return np.array([q0, *inner, q1])


def lifted_polyline(leaf: ReducedLeaf, xs: np.ndarray) -> np.ndarray:
    """The lifted path through the reduced points ``xs`` (each straight move lifted)."""
    out = [leaf.lift(xs[0])]
    for a, b in zip(xs[:-1], xs[1:]):
        out.extend(leaf.lifted_path(a, b)[1:])
    return np.array(out)


def _max_abs(v: np.ndarray) -> float:
    return float(np.max(np.abs(v))) if v.size else 0.0


@dataclass
class LeafMotion:
    """Straight moves on a leaf: lifted through the free joints when the leaf is explicit
    (:class:`ReducedLeaf`), projected step by step otherwise (HPP's progressive projector,
    which rejects jumps). ``straight`` returns the waypoints of the move (both ends
    included) or ``None`` when it leaves the leaf."""

    constraints: ConstraintSet
    reduced: ReducedLeaf | None
    projection_step: float = 0.05

    @classmethod
    def of(cls, constraints: ConstraintSet, template: np.ndarray, projection_step: float = 0.05) -> "LeafMotion":
        return cls(constraints, ReducedLeaf.of(constraints, template), projection_step)

    def straight(self, qa: np.ndarray, qb: np.ndarray) -> np.ndarray | None:
        if self.reduced is not None:
            w = self.reduced.lifted_path(self.reduced.coordinates(qa), self.reduced.coordinates(qb))
            # the ends are qa and qb themselves (on the leaf up to the solver's threshold), so
            # that consecutive segments meet exactly
            w[0], w[-1] = qa, qb
            return w
        from manipulation.constraints import ProgressiveProjector

        path = ProgressiveProjector(self.constraints, self.projection_step).project(qa, qb)
        if not path.success:
            return None
        w = path.waypoints.copy()
        w[-1] = qb  # the projected end is qb itself, up to the solver's threshold
        return w

    def length(self, waypoints: np.ndarray) -> float:
        """Length in the coordinates the planner moves (the free joints when explicit)."""
        model = self.constraints.model
        if self.reduced is not None:
            x = waypoints[:, self.reduced.slots]
            return float(np.sum(np.linalg.norm(np.diff(x, axis=0), axis=1)))
        return float(sum(pin.distance(model, a, b) for a, b in zip(waypoints[:-1], waypoints[1:])))

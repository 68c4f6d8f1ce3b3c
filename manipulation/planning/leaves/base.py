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

from collections.abc import Callable
from dataclasses import dataclass, field

import numpy as np
import pinocchio as pin

from manipulation.constraints import ConstraintSet, ProgressiveProjector, ProjectedPath


def free_slots(constraints: ConstraintSet) -> np.ndarray | None:
    """Configuration slots of the free tangent columns when each is a 1-dof joint whose
    coordinate is its tangent (revolute, prismatic) or a column of a planar root or of a
    continuous joint (charted by angles: see :func:`free_chart`); ``None`` otherwise."""
    chart = free_chart(constraints)
    return None if chart is None else chart[0]


def free_chart(constraints: ConstraintSet) -> tuple[np.ndarray, np.ndarray, np.ndarray] | None:
    """``(slots, planar, angles)``: the configuration slots of the free 1-dof joints, the
    first slot of each free planar joint (x y cos sin), charted as (x, y, yaw) with
    ``yaw = atan2(sin, cos)``, and the first slot of each free continuous joint (cos sin),
    charted by its angle; ``None`` when a free column belongs to another joint kind (a
    free-flyer: no global chart) or a planar joint is only partly free."""
    model = constraints.model
    by_column, planar_of, angle_of = {}, {}, {}
    for j in model.joints[1:]:
        if j.nq == 1 and j.nv == 1:
            by_column[j.idx_v] = j.idx_q
        elif j.shortname() == "JointModelPlanar":
            for k in range(3):
                planar_of[j.idx_v + k] = j.idx_q
        elif j.nq == 2 and j.nv == 1:  # revolute unbounded
            angle_of[j.idx_v] = j.idx_q
    cols = list(constraints.free_columns)
    slots, planar, angles = [], [], []
    for c in cols:
        if c in by_column:
            slots.append(by_column[c])
        elif c in angle_of:
            angles.append(angle_of[c])
        elif c in planar_of:
            if planar_of[c] not in planar:
                planar.append(planar_of[c])
        else:
            return None
    for iq in planar:
        iv = next(j.idx_v for j in model.joints[1:] if j.idx_q == iq)
        if not all(iv + k in cols for k in range(3)):
            return None
    return np.array(slots, dtype=int), np.array(planar, dtype=int), np.array(angles, dtype=int)


@dataclass
class ReducedLeaf:
    """An explicit leaf and its free coordinates (see the module docstring): the 1-dof
    joints' ``slots``, then (x, y, yaw) of each ``planar`` root, then the angle of each
    continuous joint (``angles``). ``template`` supplies the slots that no constraint
    writes and that are not free."""

    constraints: ConstraintSet
    slots: np.ndarray
    template: np.ndarray
    tolerance: float = 2.5e-5
    planar: np.ndarray = field(default_factory=lambda: np.zeros(0, dtype=int))
    yaw_bounds: np.ndarray = field(default_factory=lambda: np.zeros((0, 2)))
    angles: np.ndarray = field(default_factory=lambda: np.zeros(0, dtype=int))

    @classmethod
    def of(cls, constraints: ConstraintSet, template: np.ndarray, tolerance: float = 2.5e-5,
           yaw_bounds: dict[int, tuple[float, float]] | None = None) -> "ReducedLeaf | None":
        """The reduced view of ``constraints`` if it is explicit in 1-dof joints and planar
        roots (``yaw_bounds``: first slot of a planar root -> its yaw range)."""
        if constraints.implicit:
            return None
        chart = free_chart(constraints)
        if chart is None:
            return None
        slots, planar, angles = chart
        yaw = np.array([(yaw_bounds or {}).get(int(i), (-np.pi, np.pi)) for i in planar], dtype=float).reshape(-1, 2)
        return cls(constraints, slots, np.array(template, dtype=float), tolerance, planar, yaw, angles)

    @property
    def model(self) -> pin.Model:
        return self.constraints.model

    @property
    def dimension(self) -> int:
        return len(self.slots) + 3 * len(self.planar) + len(self.angles)

    @property
    def lower(self) -> np.ndarray:
        lo = self.model.lowerPositionLimit
        return np.concatenate([lo[self.slots]] + [(lo[i], lo[i + 1], y[0]) for i, y in zip(self.planar, self.yaw_bounds)]
                              + [np.full(len(self.angles), -np.pi)])

    @property
    def upper(self) -> np.ndarray:
        hi = self.model.upperPositionLimit
        return np.concatenate([hi[self.slots]] + [(hi[i], hi[i + 1], y[1]) for i, y in zip(self.planar, self.yaw_bounds)]
                              + [np.full(len(self.angles), np.pi)])

    def coordinates(self, q: np.ndarray) -> np.ndarray:
        q = np.asarray(q, dtype=float)
        return np.concatenate([q[self.slots]] + [(q[i], q[i + 1], np.arctan2(q[i + 3], q[i + 2])) for i in self.planar]
                              + [np.arctan2(q[self.angles + 1], q[self.angles])])

    def lift(self, x: np.ndarray) -> np.ndarray:
        q = self.template.copy()
        n = len(self.slots)
        q[self.slots] = x[:n]
        for k, i in enumerate(self.planar):
            px, py, yaw = x[n + 3 * k:n + 3 * k + 3]
            q[i:i + 4] = (px, py, np.cos(yaw), np.sin(yaw))
        theta = x[n + 3 * len(self.planar):]
        q[self.angles], q[self.angles + 1] = np.cos(theta), np.sin(theta)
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
    refine_chords: bool = True
    """On a closed chain, whether a projected move's chords are cut until their midpoints
    are on the leaf (what a plan needs); a lazy search (``closed_chain.py``) moves
    without, its path refined once at the end."""

    @classmethod
    def of(cls, constraints: ConstraintSet, template: np.ndarray, projection_step: float = 0.05,
           yaw_bounds: dict[int, tuple[float, float]] | None = None) -> "LeafMotion":
        return cls(constraints, ReducedLeaf.of(constraints, template, yaw_bounds=yaw_bounds), projection_step)

    def straight(self, qa: np.ndarray, qb: np.ndarray,
                 accept: Callable[[np.ndarray], bool] | None = None) -> np.ndarray | None:
        """The waypoints of the move ``qa -> qb`` or ``None``; ``accept``: a necessary
        condition on every waypoint (collision-free) that a projected move checks sample by
        sample, giving up at the first that fails (:meth:`projected`)."""
        if self.reduced is not None:
            w = self.reduced.lifted_path(self.reduced.coordinates(qa), self.reduced.coordinates(qb))
            # the ends are qa and qb themselves (on the leaf up to the solver's threshold), so
            # that consecutive segments meet exactly
            w[0], w[-1] = qa, qb
            return w
        from manipulation.planning.leaves.closed_chain import chords_on_leaf

        path = self.projected(qa, qb, accept)
        if not path.success:
            return None
        w = path.waypoints.copy()
        w[-1] = qb  # the projected end is qb itself, up to the solver's threshold
        # the plan file means straight chords between the samples: each is cut until its
        # midpoint is on the leaf (a curved leaf, a whole body balancing, bends them away)
        return chords_on_leaf(self.constraints, w) if self.refine_chords else w

    def projected(self, qa: np.ndarray, qb: np.ndarray, accept: Callable[[np.ndarray], bool] | None = None) -> ProjectedPath:
        """The move ``qa -> qb`` projected on an implicit leaf (``ProgressiveProjector``),
        its chords not refined; cut before the first sample that fails ``accept`` (its
        reason ``"rejected"``): a move that must be valid as a whole, or whose valid prefix
        only is kept, needs no sample beyond."""
        return ProgressiveProjector(self.constraints, self.projection_step).project(qa, qb, accept)

    def length(self, waypoints: np.ndarray) -> float:
        """Length in the coordinates the planner moves (the free joints when explicit)."""
        model = self.constraints.model
        if self.reduced is not None:
            x = np.array([self.reduced.coordinates(q) for q in waypoints])
            return float(np.sum(np.linalg.norm(np.diff(x, axis=0), axis=1)))
        return float(sum(pin.distance(model, a, b) for a, b in zip(waypoints[:-1], waypoints[1:])))

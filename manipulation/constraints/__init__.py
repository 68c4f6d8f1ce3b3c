"""Numerical constraints on a pinocchio model, their explicit/implicit solver and the
projection of paths on a leaf. Depends on numpy, pinocchio and coal only.

- functions: :class:`DifferentiableFunction`, :class:`RelativeTransformation`,
  :class:`Transformation`, :class:`Placement`, :class:`PlacementComplement`,
  :class:`LockedJoint` (helpers: :func:`grasp`, :func:`grasp_complement`,
  :func:`pregrasp`, :func:`preplacement`)
- constraints: :class:`Implicit` (per-row :class:`Comparison`), explicit ones
  (:class:`ExplicitRelativePose`, :func:`explicit_grasp`, :class:`ExplicitPlacement`,
  :class:`ExplicitLockedJoint`)
- solving: :class:`ConstraintSet` (``project``, ``set_rhs_from``...), :class:`SolverSettings`,
  :class:`SolverResult`, :class:`ProgressiveProjector`, :class:`ProjectedPath`

A state and a leaf of it, on any pinocchio model (frames by name or id)::

    g = explicit_grasp(model, "ur3/gripper", "box/handle")           # box follows gripper
    on_table = Implicit.equal_to_zero(Placement(model, [box_bottom], [table_top]))
    state = ConstraintSet(model, [on_table], [g])                      # intersec waypoint
    res = state.project(q)              # SolverResult(success, q, residual, iterations, status)
    leaf = ConstraintSet(model, [], [g, ExplicitPlacement(model, [box_bottom], [table_top])])
    leaf = leaf.with_rhs_from(res.q)    # the leaf through res.q (a cheap copy per tree node)
    path = ProgressiveProjector(leaf, step=0.05).project(res.q, q_goal)

Conventions: configurations are pinocchio vectors (free-flyer x y z qx qy qz qw);
Jacobians are w.r.t. the tangent space (``pin.integrate``); a pose error is
``[t, log3 R]`` of frame b in frame a; HPP's grasp conventions (handle x axis = approach,
pregrasp at -clearance along it, placement 1e-4 above the support).
"""

from .constraint_set import ConstraintSet
from .contact import DEFAULT_MARGIN, Placement, PlacementComplement, preplacement, tilt
from .explicit import (
    Explicit,
    ExplicitLockedJoint,
    ExplicitPlacement,
    ExplicitRelativePose,
    explicit_grasp,
)
from .function import DifferentiableFunction
from .implicit import Comparison, Implicit
from .kinematics import Kinematics
from .locked_joint import LockedJoint
from .path_projection import ProgressiveProjector, ProjectedPath
from .polygon import ConvexPolygon
from .solver import SolverResult, SolverSettings
from .transformation import (
    FULL_MASK,
    RelativeTransformation,
    Transformation,
    complement_mask,
    grasp,
    grasp_complement,
    pose_error,
    pose_from_error,
    pregrasp,
    pregrasp_offset,
)

__all__ = [
    "DEFAULT_MARGIN",
    "FULL_MASK",
    "Comparison",
    "ConstraintSet",
    "ConvexPolygon",
    "DifferentiableFunction",
    "Explicit",
    "ExplicitLockedJoint",
    "ExplicitPlacement",
    "ExplicitRelativePose",
    "Implicit",
    "Kinematics",
    "LockedJoint",
    "Placement",
    "PlacementComplement",
    "ProgressiveProjector",
    "ProjectedPath",
    "RelativeTransformation",
    "SolverResult",
    "SolverSettings",
    "Transformation",
    "complement_mask",
    "explicit_grasp",
    "grasp",
    "grasp_complement",
    "pose_error",
    "pose_from_error",
    "pregrasp",
    "pregrasp_offset",
    "preplacement",
    "tilt",
]

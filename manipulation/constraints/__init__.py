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

Solving (:mod:`.solver`): explicit constraints by substitution, the implicit ones by a
damped (Levenberg-Marquardt) Newton iteration on the free columns, the damping 0.1 then
down to 0.01 times the squared error; at most two evaluations per iteration (the full
step, then the minimizer of the quadratic model through it) and a stop after 2 slow
iterations in a row. An evaluation is one pinocchio joint-Jacobian pass shared by every
constraint, each constraint's Jacobian one small k x 6 map times a frame Jacobian. On a
state whose placed object the gripper approaches (pregrasp), the object starts on the
leaf nearest to the input and slides on its support (``ConstraintSet.sliding``: 3
variables instead of 6 and 2 rows instead of the placement's 5).

Measured by ``benchmarks/bench_projection.py`` (300 random configurations of
ur3-spheres, HPP 9.0.2's ``graph.applyStateConstraints`` on the same ones in the same
run, best median of 5 rounds, one 2-core machine, two runs): median time per projection
0.9-1.1x HPP's on free, 0.4-0.7x on the grasps, 1.4-2.0x on pregrasp, 1.4-1.8x on
intersec, 1.35-1.5x on preplace (0.5-0.9 ms; 1.9-2.4 ms, 0.9-1.2 ms and 1.0-1.2 ms
before the sliding placement and the damping schedule); success 61-67 % on the waypoint
states where HPP has 57-60 %.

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

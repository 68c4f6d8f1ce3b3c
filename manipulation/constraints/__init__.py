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

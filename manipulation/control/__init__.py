"""Task-based control: one hierarchical task stack per segment of the plan, solved each
control step as a cascade of QPs (or with damped pseudo-inverses)."""

from manipulation.control.controller import ControlOutput, Controller, ObjectSlot
from manipulation.control.gains import AdaptiveGain, ConstantGain, Gain
from manipulation.control.solvers import PseudoInverseSolver, QPCascade, make_solver
from manipulation.control.stack import Level, TaskStack, stacks_to_json
from manipulation.control.state import ControlState
from manipulation.control.synthesis import KINDS, stack_for_segment
from manipulation.control.tasks import (
    BasePoseTask,
    CenterOfMassTask,
    JointLimits,
    PlanarBaseTask,
    PostureTask,
    RelativePoseTask,
    SystemTask,
    Task,
    TaskFrame,
)
from manipulation.control.trajectory import ConstantPose, JointTrajectory, PlannedRelativePose, PoseInterpolation

__all__ = [
    "KINDS", "AdaptiveGain", "BasePoseTask", "CenterOfMassTask", "ConstantGain", "ConstantPose", "ControlOutput",
    "ControlState", "Controller", "Gain", "JointLimits", "JointTrajectory", "Level", "ObjectSlot", "PlanarBaseTask", "PlannedRelativePose",
    "PoseInterpolation", "PostureTask", "PseudoInverseSolver", "QPCascade", "RelativePoseTask", "SystemTask", "Task",
    "TaskFrame", "TaskStack", "make_solver", "stack_for_segment", "stacks_to_json",
]

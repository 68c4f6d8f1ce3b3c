"""Tasks of the controller: one concept per module."""

from manipulation.control.tasks.base import Task
from manipulation.control.tasks.gaze import GazeTask
from manipulation.control.tasks.limits import JointLimits
from manipulation.control.tasks.posture import PostureTask
from manipulation.control.tasks.relative_pose import RelativePoseTask, TaskFrame
from manipulation.control.tasks.system import BasePoseTask, CenterOfMassTask, PlanarBaseTask, SystemTask, planar_base_tasks, system_tasks

__all__ = ["BasePoseTask", "CenterOfMassTask", "GazeTask", "JointLimits", "PlanarBaseTask", "PostureTask", "RelativePoseTask",
           "SystemTask", "Task", "TaskFrame", "planar_base_tasks", "system_tasks"]

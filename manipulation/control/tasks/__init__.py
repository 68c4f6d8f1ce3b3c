"""Tasks of the controller: one concept per module."""

from manipulation.control.tasks.base import Task
from manipulation.control.tasks.limits import JointLimits
from manipulation.control.tasks.posture import PostureTask
from manipulation.control.tasks.relative_pose import RelativePoseTask, TaskFrame
from manipulation.control.tasks.system import BasePoseTask, CenterOfMassTask, SystemTask, system_tasks

__all__ = ["BasePoseTask", "CenterOfMassTask", "JointLimits", "PostureTask", "RelativePoseTask", "SystemTask",
           "Task", "TaskFrame", "system_tasks"]

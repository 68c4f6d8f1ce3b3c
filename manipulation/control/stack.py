"""A task stack: the frozen description of what one segment of the plan runs."""

from __future__ import annotations

import json
from dataclasses import dataclass

import numpy as np

from manipulation.control.tasks.base import Task
from manipulation.control.tasks.limits import JointLimits
from manipulation.control.trajectory import JointTrajectory

STACKS_FORMAT = "manip.stacks/1"


@dataclass(frozen=True)
class Level:
    """Tasks of equal priority; their rows are stacked, each scaled by sqrt(weight)."""

    name: str
    tasks: tuple[Task, ...]

    def describe(self) -> dict:
        return {"name": self.name, "tasks": [t.describe() for t in self.tasks]}


@dataclass(frozen=True)
class TaskStack:
    r"""Hard limits, then ``levels`` in decreasing priority (system tasks, transition task,
    posture). The segment runs from ``start`` to ``end`` (planned times); it is complete
    when every task is within its tolerance and the planned time has elapsed.

    ``model_configuration(t)`` is the modelled composite configuration: where objects are
    when nothing measures them (the planned trajectory).
    """

    name: str
    kind: str
    limits: JointLimits
    levels: tuple[Level, ...]
    start: float
    end: float
    model_trajectory: JointTrajectory | None = None  # the planned segment

    def tasks(self) -> tuple[Task, ...]:
        return tuple(t for lv in self.levels for t in lv.tasks)

    def converged(self, errors: dict[str, np.ndarray]) -> dict[str, bool]:
        """Task name -> whether its error is within its tolerance."""
        return {task.name: task.is_converged(errors[task.name]) for task in self.tasks()}

    def is_complete(self, converged: dict[str, bool], t: float) -> bool:
        return t >= self.end and all(converged.values())

    def model_configuration(self, t: float) -> np.ndarray | None:
        if self.model_trajectory is None:
            return None
        return self.model_trajectory.sample(t)[0]

    def describe(self) -> dict:
        return {"name": self.name, "kind": self.kind, "start": self.start, "end": self.end,
                "levels": [{"name": "hard_limits", "tasks": [self.limits.describe()]}] + [lv.describe() for lv in self.levels]}


def stacks_to_json(stacks: list[TaskStack], problem_sha256: str | None = None) -> str:
    """The JSON document ``manip execute --dump-stacks`` writes."""
    doc = {"format": STACKS_FORMAT, "problem_sha256": problem_sha256, "stacks": [s.describe() for s in stacks]}
    return json.dumps(doc, indent=2)

"""Errors a user can cause. Each carries one paragraph naming the thing and the fix, and
the process exit code the CLI returns for it."""

from __future__ import annotations


class ManipError(Exception):
    """Base of every error that is the user's to fix. ``str(e)`` is the whole message."""

    exit_code = 2


class ProblemError(ManipError):
    """The problem file (or a file it names) is wrong."""

    exit_code = 2


class PlanningFailed(ManipError):
    """No plan was found within the limits."""

    exit_code = 3


class ExecutionFailed(ManipError):
    """A segment of the plan could not be executed."""

    exit_code = 4


class InvalidArgument(ManipError):
    """An argument names something that does not exist (a planner, a format, a seed range)."""

    exit_code = 2


class Interrupted(ManipError):
    """Ctrl-C stopped a batch: the runs done so far were printed, the workers stopped."""

    exit_code = 130

"""Execution of a plan in MuJoCo: what each segment does (``segments``), its task stack
(``stacks``, ``references``), what the cameras see (``perception``), the control loop
(``executor``), model errors on purpose (``perturbation``), the report (``report``) and
the recordings of a run (``video``, ``mcap``)."""

from manipulation.execution.executor import ExecutionOptions, Executor, Trace, execute, failure_error
from manipulation.execution.perturbation import Perturbation, parse_perturbation, parse_range, random_perturbation
from manipulation.execution.report import ExecutionReport, Failure, ObjectResult
from manipulation.execution.segments import PlanMismatch, SegmentRole, classify
from manipulation.execution.stacks import segment_stack

__all__ = ["ExecutionOptions", "ExecutionReport", "Executor", "Failure", "ObjectResult", "Perturbation", "PlanMismatch",
           "SegmentRole", "Trace", "classify", "execute", "failure_error", "parse_perturbation", "parse_range",
           "random_perturbation", "segment_stack"]

"""Reading an execution report back (``manip execute -o report.json``): the parts other
tools use, checked; the rest of the file is kept as it is.

The ``trace`` section (absent from reports of older versions) holds the task errors
sampled over simulated time and the simulated composite configuration, sampled more
sparsely (``q_t``, ``q``)."""

from __future__ import annotations

from dataclasses import dataclass
from pathlib import Path

import numpy as np
from pydantic import BaseModel, ConfigDict, Field, ValidationError, model_validator

from manipulation.errors import ManipError
from manipulation.execution.report import REPORT_FORMAT
from manipulation.io import read_json


class ReportFileError(ManipError):
    """A report file cannot be read back."""

    exit_code = 2


class SegmentEntry(BaseModel):
    model_config = ConfigDict(extra="allow", frozen=True)

    index: int
    transition: str
    kind: str
    start: float
    planned_start: float
    planned_end: float
    end: float | None = None
    task_errors: dict[str, dict[str, float]] = Field(default_factory=dict)


class TraceEntry(BaseModel):
    model_config = ConfigDict(extra="allow", frozen=True)

    t: list[float]
    segment: list[int]
    transition_position: list[float | None]
    transition_orientation: list[float | None]
    posture: list[float]
    boundaries: list[float] = Field(default_factory=list)
    q_t: list[float] = Field(default_factory=list)
    q: list[list[float]] = Field(default_factory=list)

    @model_validator(mode="after")
    def _lengths(self) -> "TraceEntry":
        n = len(self.t)
        for name in ("segment", "transition_position", "transition_orientation", "posture"):
            if len(getattr(self, name)) != n:
                raise ValueError(f"trace.{name} has {len(getattr(self, name))} samples, trace.t has {n}")
        if len(self.q) != len(self.q_t):
            raise ValueError(f"trace.q has {len(self.q)} samples, trace.q_t has {len(self.q_t)}")
        if len({len(q) for q in self.q}) > 1:
            raise ValueError("the configurations of trace.q have different sizes")
        return self


class ReportModel(BaseModel):
    model_config = ConfigDict(extra="allow", frozen=True)

    format: str
    plan: str = Field(description="the plan file, as given to 'manip execute'")
    problem: str
    problem_sha256: str
    success: bool
    failure: dict | None = None
    vision: bool
    simulated_s: float
    segments: list[SegmentEntry]
    trace: TraceEntry | None = None


@dataclass(frozen=True)
class ErrorTrace:
    """Task errors over simulated time (nan where a segment has no transition task)."""

    t: np.ndarray
    segment: np.ndarray
    transition_position: np.ndarray
    transition_orientation: np.ndarray
    posture: np.ndarray


@dataclass(frozen=True)
class ReportFile:
    path: Path
    model: ReportModel
    errors: ErrorTrace | None  # None: the report holds no trace
    trajectory_t: np.ndarray  # (k,) s
    trajectory_q: np.ndarray  # (k, nq); empty when the report holds no simulated trajectory

    @property
    def has_trajectory(self) -> bool:
        return len(self.trajectory_t) > 0


def _floats(values: list[float | None]) -> np.ndarray:
    return np.array([np.nan if v is None else v for v in values], dtype=float)


def read_report(path: str | Path) -> ReportFile:
    """The report at ``path``; :class:`ReportFileError` naming what is wrong otherwise."""
    path = Path(path)
    raw = read_json(path, ReportFileError, "report file", f"Write one with 'manip execute PLAN -o {path.name}'.")
    if not isinstance(raw, dict) or raw.get("format") != REPORT_FORMAT:
        found = raw.get("format") if isinstance(raw, dict) else type(raw).__name__
        raise ReportFileError(f"{path}: report format '{found}' is not '{REPORT_FORMAT}'. Reports are written by 'manip execute -o'.")
    try:
        m = ReportModel.model_validate(raw)
    except ValidationError as e:
        first = e.errors()[0]
        loc = ".".join(str(x) for x in first["loc"])
        raise ReportFileError(f"{path}: invalid report file at '{loc}': {first['msg']}. Re-run 'manip execute -o' rather than edit a report.") from None
    tr = m.trace
    if tr is None:
        return ReportFile(path, m, None, np.zeros(0), np.zeros((0, 0)))
    errors = ErrorTrace(np.array(tr.t, dtype=float), np.array(tr.segment, dtype=int), _floats(tr.transition_position),
                        _floats(tr.transition_orientation), np.array(tr.posture, dtype=float))
    q = np.array(tr.q, dtype=float) if tr.q else np.zeros((0, 0))
    return ReportFile(path, m, errors, np.array(tr.q_t, dtype=float), q)

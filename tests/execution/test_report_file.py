"""Reading a report back: the trace the executor recorded, and refused files."""

from __future__ import annotations

import json
from pathlib import Path

import numpy as np
import pytest

from manipulation.execution.executor import Trace
from manipulation.execution.report import ExecutionReport, SegmentRecord
from manipulation.execution.report_file import ReportFileError, read_report


def _report(tmp_path: Path, trace: Trace | None) -> Path:
    report = ExecutionReport("plan.json", "p.yaml", "ab" * 32, False, "qp", [])
    report.segments.append(SegmentRecord(0, "t0", "transit", 0.0, 0.1, 1.1, end=1.2))
    report.simulated_s = 1.2
    doc = report.to_dict() if trace is None else {**report.to_dict(), "trace": trace.to_dict()}
    path = tmp_path / "report.json"
    path.write_text(json.dumps(doc))
    return path


def test_the_trace_reads_back_with_its_gaps(tmp_path: Path) -> None:
    trace = Trace(t=[0.0, 0.01], segment=[0, 0], transition_position=[float("nan"), 0.002],
                  transition_orientation=[float("nan"), 0.01], posture=[0.0, 0.001], boundaries=[0.0],
                  q_t=[0.0], q=[[0.1, 0.2, 0.3]])
    r = read_report(_report(tmp_path, trace))
    assert r.has_trajectory and r.trajectory_q.shape == (1, 3)
    assert np.isnan(r.errors.transition_position[0]) and r.errors.transition_position[1] == 0.002
    assert r.model.segments[0].planned_start == 0.1


def test_a_report_without_trace_has_no_trajectory(tmp_path: Path) -> None:
    r = read_report(_report(tmp_path, None))
    assert r.errors is None and not r.has_trajectory


@pytest.mark.parametrize("edit, message", [
    (lambda d: d.update(format="other/1"), "is not 'manip-execution-report/1'"),
    (lambda d: d["trace"].update(q=[[0.0, 1.0], [0.0]], q_t=[0.0, 1.0]), "different sizes"),
    (lambda d: d["trace"].update(posture=[0.0]), "trace.posture has 1 samples"),
    (lambda d: d.pop("segments"), "invalid report file at 'segments'"),
])
def test_broken_reports_are_refused(tmp_path: Path, edit, message: str) -> None:
    trace = Trace(t=[0.0, 0.01], segment=[0, 0], transition_position=[0.0, 0.0], transition_orientation=[0.0, 0.0],
                  posture=[0.0, 0.0])
    path = _report(tmp_path, trace)
    doc = json.loads(path.read_text())
    edit(doc)
    path.write_text(json.dumps(doc))
    with pytest.raises(ReportFileError, match=message):
        read_report(path)

"""What ``manip view FILE`` shows, from the file's kind: a problem (YAML), a plan
(``manip-plan/1``) or an execution report (``manip-execution-report/1``, whose plan it
names and reads too)."""

from __future__ import annotations

from dataclasses import dataclass
from pathlib import Path

from manipulation.errors import ManipError
from manipulation.execution.report import REPORT_FORMAT
from manipulation.io import read_json
from manipulation.execution.report_file import ReportFile, read_report
from manipulation.graph import ConstraintGraph, compile_graph
from manipulation.planning.plan_file import FORMAT as PLAN_FORMAT
from manipulation.planning.plan_file import Plan
from manipulation.scene import build_scene
from manipulation.scene.builder import Scene
from manipulation.spec import load_problem

PROBLEM_SUFFIXES = (".yaml", ".yml")


class ViewInputError(ManipError):
    """The file given to ``manip view`` is none of the kinds it shows, or does not fit."""

    exit_code = 2


@dataclass(frozen=True)
class ViewInput:
    kind: str  # 'problem' | 'plan' | 'report'
    path: Path
    scene: Scene
    graph: ConstraintGraph
    plan: Plan | None = None
    report: ReportFile | None = None


def _json_format(path: Path) -> str | None:
    raw = read_json(path, ViewInputError, "file", "Give a problem (.yaml), a plan (from 'manip plan -o') "
                    "or an execution report (from 'manip execute -o').")
    return raw.get("format") if isinstance(raw, dict) else None


def _report_plan(report: ReportFile) -> Path:
    """The report's plan file, as written or relative to the report."""
    named = Path(report.model.plan)
    if not report.model.plan:
        raise ViewInputError(f"{report.path}: the report names no plan file; give it with --plan PLAN.")
    if named.is_absolute() or named.exists():
        return named
    return report.path.parent / named


def _plan_and_scene(path: Path, problem: Path | None):
    """The plan file's record and its problem's scene, checked as ``manip execute`` does."""
    from manipulation import api

    run = api.load_plan(path, problem)
    return run.record, run.problem.scene


def open_view_input(path: Path, problem: Path | None = None, plan: Path | None = None) -> ViewInput:
    """The scene, graph, plan and report that ``path`` stands for; ``problem`` and ``plan``
    override the files a plan or a report names."""
    if path.suffix.lower() in PROBLEM_SUFFIXES:
        scene = build_scene(load_problem(path))
        return ViewInput("problem", path, scene, compile_graph(scene))
    fmt = _json_format(path)
    if fmt == PLAN_FORMAT:
        p, scene = _plan_and_scene(path, problem)
        return ViewInput("plan", path, scene, compile_graph(scene), plan=p)
    if fmt == REPORT_FORMAT:
        report = read_report(path)
        plan_path = plan if plan is not None else _report_plan(report)
        if not plan_path.exists():
            raise ViewInputError(f"{path}: the report's plan '{report.model.plan}' does not exist here; give it with --plan PLAN.")
        p, scene = _plan_and_scene(plan_path, problem)
        if p.problem_sha256 != report.model.problem_sha256:
            raise ViewInputError(f"{path}: the report is of a run of another problem than the plan '{plan_path}' "
                                 f"(SHA-256 {report.model.problem_sha256[:12]}... vs {p.problem_sha256[:12]}...). "
                                 "Give the plan that was executed with --plan PLAN.")
        if report.has_trajectory and report.trajectory_q.shape[1] != scene.nq:
            raise ViewInputError(f"{path}: the report's simulated configurations have {report.trajectory_q.shape[1]} "
                                 f"values, the problem's layout {scene.nq}. Re-run 'manip execute -o' with this version.")
        return ViewInput("report", path, scene, compile_graph(scene), plan=p, report=report)
    raise ViewInputError(f"{path}: format '{fmt}' is none that 'manip view' shows: a problem (.yaml), a plan "
                         f"('{PLAN_FORMAT}') or an execution report ('{REPORT_FORMAT}').")


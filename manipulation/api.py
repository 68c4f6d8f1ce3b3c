"""The Python API: the ``manip`` commands as objects, for notebooks and larger programs.

    import manipulation

    problem = manipulation.load("problems/ur3_box_table.yaml")   # manip validate
    graph = problem.graph()                                      # manip graph
    plan = problem.plan(planner="rrt", seed=3)                   # manip plan
    plan.save("plan.json")
    plan.check().raise_for_failures()                            # manip check-plan
    report = plan.execute(vision=False)                          # manip execute
    report.save("report.json")
    plan = manipulation.load_plan("plan.json")

``docs/api.md`` has the whole tour.

Each method raises what the command prints: a :class:`~manipulation.errors.ManipError`
subclass whose message names the file, line and column, the thing and the fix, and whose
``exit_code`` is the command's. A failed check or execution is a result, not an error:
``PlanCheck.raise_for_failures`` and ``Report.raise_for_failure`` raise the command's error.

The pipeline's stages are imported when first used, so ``import manipulation`` stays fast.
"""

from __future__ import annotations

import time
from collections.abc import Callable, Iterator, Sequence
from dataclasses import dataclass
from functools import cached_property
from pathlib import Path
from typing import TYPE_CHECKING, Any, Literal, Protocol

from manipulation.errors import ExecutionFailed, InvalidArgument, ManipError

if TYPE_CHECKING:
    from manipulation.execution import ExecutionReport, Perturbation, SegmentRole, Trace
    from manipulation.graph import ConstraintGraph
    from manipulation.graph.checks import Finding
    from manipulation.graph.model import State
    from manipulation.planning.diagnostics import Diagnostics
    from manipulation.planning.plan_file import Plan as PlanRecord, Segment
    from manipulation.planning.validation.check import Failure as CheckFailure
    from manipulation.scene import Scene

GraphFormat = Literal["dot", "json", "svg", "png"]
FORMAT_OF_SUFFIX: dict[str, GraphFormat] = {".dot": "dot", ".gv": "dot", ".json": "json", ".svg": "svg", ".png": "png"}


class PlanInvalid(ManipError):
    """A plan file fails its re-validation."""

    exit_code = 1


class StepRecorder(Protocol):
    """What ``Plan.execute(recorders=...)`` calls: once per simulation step with the
    simulator and the time, then ``close(keep)``; ``keep`` is false when the run was
    interrupted by an exception (the recorder then leaves no partial file)."""

    def __call__(self, sim: Any, t: float) -> None: ...

    def close(self, keep: bool = True) -> None: ...


def load(path: str | Path) -> Problem:
    """Read, validate and compile a problem file (``manip validate``).

    Raises :class:`~manipulation.errors.ProblemError` (located at the file, line and
    column) for anything wrong in the file or in the model files it names."""
    from manipulation.scene import build_scene
    from manipulation.spec import load_problem

    return Problem(build_scene(load_problem(Path(path))))


def load_plan(path: str | Path, problem: str | Path | None = None) -> Plan:
    """Read a plan file written by ``manip plan`` or :meth:`Plan.save`.

    ``problem`` replaces the problem file the plan names (``--problem``). Raises
    ``PlanFileError`` when the file is missing, not JSON or not a plan; the problem is
    read when first needed (:attr:`Plan.problem`)."""
    from manipulation.planning.plan_file import read_plan

    path = Path(path)
    return Plan(read_plan(path), path=path, problem_file=None if problem is None else Path(problem))


class Problem:
    """A problem file compiled into its scene: robots, objects, grippers, handles,
    contact surfaces and the collision model (``scene``), and its settings."""

    scene: Scene

    def __init__(self, scene: Scene) -> None:
        self.scene = scene

    def __repr__(self) -> str:
        return f"<manipulation.Problem {self.path}>"

    @property
    def path(self) -> Path:
        return Path(self.scene.loaded.path)

    def summary(self) -> dict[str, Any]:
        """What the compiler understood, as ``manip info --json`` prints it (the
        configuration layout, joints, frames, collision pairs, init/goal collisions)."""
        from manipulation.scene.summary import scene_summary

        return scene_summary(self.scene)

    def graph(self) -> Graph:
        """The constraint graph and the checks before planning (``manip graph``)."""
        return self._graph

    @cached_property
    def _graph(self) -> Graph:
        from manipulation.graph import compile_graph
        from manipulation.graph.checks import check_graph

        graph = compile_graph(self.scene)
        return Graph(graph, check_graph(graph, self.scene), self)

    def plan(self, planner: str | None = None, seed: int | None = None, timeout: float | None = None, *,
             progress: Callable[[Diagnostics], None] | None = None, started: float | None = None) -> Plan:
        """Plan a manipulation path on the constraint graph (``manip plan``).

        ``planner`` (``"sequence"`` or ``"rrt"``), ``seed`` and ``timeout`` (seconds)
        default to the problem's ``planner`` settings; ``progress`` is called with the
        planner's counters as it runs; ``started`` is the ``time.monotonic()`` the plan's
        ``total_s`` counts from (default: now). Raises
        :class:`~manipulation.errors.PlanningFailed` (exit 3) with the diagnostic when no
        plan is found in time, a ``ProblemError`` for a start or goal in collision or in
        no state, :class:`InvalidArgument` for an unknown planner."""
        from manipulation.planning.planner import check_planner, plan as run_planner

        started = time.monotonic() if started is None else started
        settings = self.scene.problem.planner
        planner = check_planner(planner or settings.planner)
        record = run_planner(self.scene, planner, settings.seed if seed is None else seed,
                             settings.timeout if timeout is None else timeout, progress, started)
        return Plan(record, problem=self)


class Graph:
    """A compiled constraint graph (``graph``: states, waypoint states, transitions) and
    what the checks found (``findings``: info, warnings and errors)."""

    graph: ConstraintGraph
    findings: tuple[Finding, ...]
    problem: Problem

    def __init__(self, graph: ConstraintGraph, findings: tuple[Finding, ...], problem: Problem) -> None:
        self.graph = graph
        self.findings = findings
        self.problem = problem

    def __repr__(self) -> str:
        return f"<manipulation.Graph {len(self.graph.states)} states, {len(self.graph.transitions)} transitions>"

    @property
    def errors(self) -> tuple[Finding, ...]:
        """The findings that make planning impossible (``manip graph`` exits 2)."""
        return tuple(f for f in self.findings if f.level == "error")

    @property
    def warnings(self) -> tuple[Finding, ...]:
        return tuple(f for f in self.findings if f.level == "warning")

    def state_at(self, which: Literal["init", "goal"]) -> State | None:
        """The main state whose grasps hold at the init or goal configuration."""
        from manipulation.graph.checks import grasps_at

        scene = self.problem.scene
        return self.graph.state_with_grasps(grasps_at(scene, scene.q_init if which == "init" else scene.q_goal))

    def to_dot(self, main_only: bool = False) -> str:
        """Graphviz DOT; ``main_only`` leaves out waypoint states and sub-transitions."""
        from manipulation.graph.export import to_dot

        return to_dot(self.graph, sub_transitions=not main_only)

    def to_json(self) -> dict[str, Any]:
        """States, transitions and their constraints as plain data (``--json``)."""
        from manipulation.graph.export import to_json

        return to_json(self.graph)

    def export(self, fmt: GraphFormat, main_only: bool = False) -> str | bytes:
        """The graph as DOT or JSON text, or SVG or PNG bytes (rendered by Graphviz's
        ``dot``: ``GraphvizMissing`` when it is not installed)."""
        import json

        from manipulation.graph.export import render

        if fmt == "json":
            return json.dumps(self.to_json(), indent=1) + "\n"
        if fmt not in FORMAT_OF_SUFFIX.values():
            raise InvalidArgument(f"'{fmt}' is not a graph format; use one of dot, json, svg, png.")
        text = self.to_dot(main_only)
        return text if fmt == "dot" else render(text, fmt)

    def save(self, path: str | Path, fmt: GraphFormat | None = None, main_only: bool = False) -> Path:
        """Write the graph atomically, in ``fmt`` or the format of the file's suffix."""
        from manipulation.io import write_atomic

        path = Path(path)
        write_atomic(path, self.export(fmt or graph_format_of(path), main_only))
        return path


def graph_format_of(path: Path) -> GraphFormat:
    """The export format a file name asks for by its suffix."""
    fmt = FORMAT_OF_SUFFIX.get(path.suffix.lower())
    if fmt is None:
        raise InvalidArgument(f"cannot tell the format of '{path}' from its suffix: give --dot, --json, --svg "
                              f"or --png, or name it *.dot, *.json, *.svg or *.png.")
    return fmt


@dataclass(frozen=True)
class PlanCheck:
    """The dense re-validation of a plan against its problem (``manip check-plan``)."""

    plan: str
    problem: Path
    segments: int
    failures: tuple[CheckFailure, ...]
    problem_changed: bool  # the problem file differs from the one the plan was made for

    @property
    def valid(self) -> bool:
        return not self.failures

    def raise_for_failures(self) -> None:
        """:class:`PlanInvalid` (exit 1) naming every failure, when there is one."""
        if self.failures:
            raise PlanInvalid(f"{self.plan}: invalid plan: " + "; ".join(str(f) for f in self.failures)
                              + ". Re-plan with 'manip plan'.")


class Plan:
    """A plan: one segment per transition taken, each a time-parameterized path of full
    configurations (``record``, the plan file's content)."""

    record: PlanRecord
    path: Path | None  # the file it was read from or last saved to

    def __init__(self, record: PlanRecord, problem: Problem | None = None, path: Path | None = None,
                 problem_file: Path | None = None) -> None:
        self.record = record
        self.path = path
        self._problem = problem
        self._problem_file = problem_file

    def __repr__(self) -> str:
        return (f"<manipulation.Plan {len(self.segments)} segments, {self.duration:.1f} s of motion, "
                f"{self.record.planner} seed {self.record.seed}>")

    @property
    def segments(self) -> tuple[Segment, ...]:
        return self.record.segments

    @property
    def duration(self) -> float:
        """Seconds of motion: every segment starts and ends at rest."""
        return sum(float(s.times[-1]) for s in self.segments)

    @property
    def waypoints(self) -> int:
        return sum(len(s.waypoints) for s in self.segments)

    @property
    def label(self) -> str:
        """How messages name the plan: its file, or "the plan" before it is saved."""
        return str(self.path) if self.path is not None else "the plan"

    def save(self, path: str | Path) -> Path:
        """Write the plan file atomically (deterministic JSON, ``manip plan -o``)."""
        from manipulation.planning.plan_file import write_plan

        path = Path(path)
        write_plan(path, self.record)
        self.path = path
        return path

    @property
    def problem(self) -> Problem:
        """The problem the plan was made for: the one that planned it, or the file it
        names (as written, or beside the plan file). ``PlanProblemMismatch`` when that
        file is missing, changed since (its SHA-256 differs) or has another layout."""
        if self._problem is None:
            from manipulation.execution.plan_input import scene_for

            scene, _ = scene_for(self.record, Path(self.label), self._problem_file)
            self._problem = Problem(scene)
        return self._problem

    def check(self) -> PlanCheck:
        """Re-validate the plan against its problem, sampling every segment densely.

        Unlike :attr:`problem`, a problem file changed since the plan was made is
        checked against its current content (``problem_changed`` says so)."""
        from manipulation.planning.plan_file import file_sha256
        from manipulation.planning.validation.check import PlanChecker

        if self._problem is not None:
            problem = self._problem
        else:
            from manipulation.execution.plan_input import problem_path

            problem = load(problem_path(self.record, Path(self.label), self._problem_file))
        changed = file_sha256(problem.path) != self.record.problem_sha256
        failures = PlanChecker(problem.scene, problem.graph().graph).failures(self.record)
        return PlanCheck(self.label, problem.path, len(self.segments), tuple(failures), changed)

    @cached_property
    def roles(self) -> tuple[SegmentRole, ...]:
        """What each segment does (approach, grasp, lift, ...): ``PlanMismatch`` when a
        segment is not a transition of the problem's graph."""
        from manipulation.execution import classify

        problem = self.problem
        return classify(problem.graph().graph, problem.scene, self.record)

    def perturbations(self, perturb: Sequence[str | Perturbation] = (),
                      perturb_range: str | tuple[float, float] | None = None, seed: int = 0) -> tuple[Perturbation, ...]:
        """``perturb`` (``"OBJECT:dx,dy,dyaw"`` texts or perturbations), then, with
        ``perturb_range`` (``"SHIFT,TURN"`` or metres and radians), every object moved at
        random within it by the generator seeded ``seed``."""
        import numpy as np

        from manipulation.execution import parse_perturbation, parse_range, random_perturbation

        objects = self.problem.scene.objects
        out = [parse_perturbation(p, objects) if isinstance(p, str) else p for p in perturb]
        if perturb_range is not None:
            shift, turn = parse_range(perturb_range) if isinstance(perturb_range, str) else perturb_range
            rng = np.random.default_rng(seed)
            out += [random_perturbation(o, shift, turn, rng) for o in objects]
        return tuple(out)

    def stacks_json(self) -> str:
        """The task stack synthesized for each segment, as JSON (``--dump-stacks``)."""
        from manipulation.control import stacks_to_json
        from manipulation.execution.stacks import planned_stacks

        return stacks_to_json(planned_stacks(self.problem.scene, self.record, self.roles), self.record.problem_sha256) + "\n"

    def execute(self, vision: bool | None = None, *, perturb: Sequence[str | Perturbation] = (),
                perturb_range: str | tuple[float, float] | None = None, seed: int = 0,
                video: str | Path | None = None, mcap: str | Path | None = None, realtime: bool = False,
                progress: Callable[[float], None] | None = None,
                recorders: Sequence[StepRecorder] = ()) -> Report:
        """Run the plan in MuJoCo with one task stack per segment (``manip execute``).

        ``vision`` (default: the problem's ``execution.vision``) closes the loop through
        the cameras and markers; ``perturb``, ``perturb_range`` and ``seed`` move the real
        objects first (:meth:`perturbations`); ``video`` writes an H.264 MP4 from an
        offscreen camera, ``mcap`` a recording Foxglove opens (``docs/export.md``); both are
        opened before the run (an unwritable path is refused first) and kept only when it
        ends; ``progress`` is called with the simulated time; every recorder sees each
        step. A failed execution is a report with ``success`` false
        (:meth:`Report.raise_for_failure` raises the command's exit-4 error); a plan of
        another problem raises ``PlanProblemMismatch``, a bad perturbation a ``ManipError``."""
        from manipulation.execution import ExecutionOptions, execute as run
        from manipulation.execution.recording import Recordings
        from manipulation.simulation import build_mujoco_model

        scene = self.problem.scene
        perturbations = self.perturbations(perturb, perturb_range, seed)
        mj = build_mujoco_model(scene)
        use_vision = scene.problem.execution.vision if vision is None else vision
        recordings = Recordings(scene, mj, _path_or_none(video), _path_or_none(mcap), use_vision)
        hooks = recordings.options()
        extra = list(recorders)
        if extra:
            steps = extra + ([hooks["on_step"]] if hooks["on_step"] is not None else [])
            hooks["on_step"] = _every(steps)
        options = ExecutionOptions(vision=use_vision, perturbations=perturbations, realtime=realtime,
                                   progress=progress, **hooks)
        try:
            report, trace = run(scene, self.record, self.roles, options, self.label, mj)
        except BaseException:
            recordings.close(keep=False)
            for r in extra:
                r.close(keep=False)
            raise
        recordings.close(report)
        for r in extra:
            r.close()
        return Report(report, trace, self)


def _path_or_none(path: str | Path | None) -> Path | None:
    return None if path is None else Path(path)


def _every(recorders: Sequence[Callable[[Any, float], None]]) -> Callable[[Any, float], None]:
    def step(sim: Any, t: float) -> None:
        for r in recorders:
            r(sim, t)

    return step


class Report:
    """What an execution did (``record``: per segment tracking errors and contacts, the
    final object errors, the failure if any) and its task errors over time (``trace``)."""

    record: ExecutionReport
    trace: Trace
    plan: Plan

    def __init__(self, record: ExecutionReport, trace: Trace, plan: Plan) -> None:
        self.record = record
        self.trace = trace
        self.plan = plan

    def __repr__(self) -> str:
        return f"<manipulation.Report {'success' if self.success else 'failed'}, {len(self.record.segments)} segments>"

    @property
    def success(self) -> bool:
        """Every segment ran and every object ended within 5 mm and 3 degrees of its goal."""
        return self.record.success

    def to_dict(self) -> dict[str, Any]:
        """The report file's content (``manip-execution-report/1``), with the run's
        trace (the simulated configurations and task errors ``manip view`` draws)."""
        return {**self.record.to_dict(), "trace": self.trace.to_dict()}

    def save(self, path: str | Path) -> Path:
        """Write the report file atomically (``manip execute -o``)."""
        from manipulation.io import write_json_atomic

        path = Path(path)
        write_json_atomic(path, self.to_dict())
        return path

    def plot(self, path: str | Path) -> Path:
        """A PNG of the task errors over time (``--plot``)."""
        from manipulation.execution.plot import plot_trace

        path = Path(path)
        plot_trace(self.trace, path, f"{self.plan.problem.path.name}: {'success' if self.success else 'failed'}")
        return path

    def raise_for_failure(self) -> None:
        """:class:`~manipulation.errors.ExecutionFailed` (exit 4) naming the failed
        segment, or the objects off their goal, when the execution failed."""
        if not self.success:
            raise self.error()

    def error(self) -> ExecutionFailed:
        from manipulation.execution import failure_error

        return failure_error(self.record)

    def final_errors(self) -> dict[str, tuple[float, float]]:
        """Per object, the final position (m) and angle (rad) error from its goal."""
        return {k: (v.position_error, v.angle_error) for k, v in self.record.objects.items()}


def bench_plan(files: Sequence[str | Path], seeds: Sequence[int], planners: Sequence[str] | None = None, *,
               timeout: float | None = None, jobs: int = 1, ray: str | None = None) -> Iterator[dict[str, Any]]:
    """Plan every (problem, seed, planner), each in a fresh process (``manip bench plan``):
    an iterator of one dict per run (problem, planner, seed, success, time, segments,
    error), in that order, computed as it is consumed. ``planners`` default to each
    problem's own; ``jobs`` local processes at a time, or the Ray cluster at ``ray``
    (``"auto"``, an address, or the session this process started with ``ray.init``).
    Results are the same whatever runs them: every plan has a process of its own."""
    from manipulation.planning.bench import bench_plan as run

    return run([Path(f) for f in files], seeds, planners, timeout, jobs, ray)


__all__ = ["Graph", "InvalidArgument", "Plan", "PlanCheck", "PlanInvalid", "Problem", "Report", "StepRecorder",
           "bench_plan", "load", "load_plan"]

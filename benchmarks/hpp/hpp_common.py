"""What the HPP side of our benchmarks shares (run with the HPP 9.0.2 peer venv's python,
never imported by ``manipulation``).

Conventions, as the peer scripts of HPP have them, so that figures compare:

* :func:`reproducible` re-executes the script once with ``PYTHONHASHSEED`` fixed (pyhpp's
  graph factory iterates over Python sets, so the order of the constraints, hence the
  random draws, changes with the hash seed) and with the library paths of the cmeel wheels
  (they carry no RPATH and resolve ``package://`` through ``ROS_PACKAGE_PATH``);
* run ``i`` seeds libc's ``rand()`` with ``seed + i`` on a cleared roadmap (HPP draws every
  random number from it; glibc's ``srand(0)`` is ``srand(1)``, so seeds start at 1);
* the time is ``planner.solve()`` only;
* one ``RUN {json}`` line per run, then one ``SUMMARY {json}`` line.

``HPP_SETTINGS=benchmark`` (the default) applies hpp_benchmark's settings (Straight steering,
Dichotomy path validation, Progressive path projector 0.01); ``HPP_SETTINGS=defaults`` keeps
pyhpp's (Discretized validation, no projector). pyhpp 9.0.2 exposes these as setter
methods: an assignment would only add a Python attribute, hence the calls below.
"""

from __future__ import annotations

import ctypes
import json
import os
import statistics
import sys
import time

WAYPOINT_SUFFIXES = ("_pregrasp", "_intersec", "_preplace")
UR3_URDF = "package://example-robot-data/robots/ur_description/urdf/ur3_gripper.urdf"
UR3_SRDF = "package://example-robot-data/robots/ur_description/srdf/ur3_gripper.srdf"
UR3_BOUNDS = {"shoulder_pan_joint": [-3.141592653589793, 4.0], "shoulder_lift_joint": [-3.141592653589793, 0.0],
              "elbow_joint": [-2.6, 2.6]}
"""HPP's UR3 bounds (hpp_benchmark), which our problem files give too."""


def reproducible(hash_seed: str = "0") -> None:
    """Re-exec this script unless the hash seed and the wheels' library paths are set."""
    prefix = os.path.join(sys.prefix, "lib", f"python{sys.version_info.major}.{sys.version_info.minor}",
                          "site-packages", "cmeel.prefix")
    wanted = {"LD_LIBRARY_PATH": os.path.join(prefix, "lib"), "ROS_PACKAGE_PATH": os.path.join(prefix, "share")}
    restart = os.environ.get("PYTHONHASHSEED") != hash_seed
    for var, path in wanted.items():
        parts = [p for p in os.environ.get(var, "").split(":") if p]
        if path not in parts:
            os.environ[var] = ":".join([path, *parts])
            restart = True
    if restart:
        os.environ["PYTHONHASHSEED"] = hash_seed
        os.execv(sys.executable, [sys.executable, *sys.argv])


def seed_rand(seed: int) -> None:
    ctypes.CDLL(None).srand(ctypes.c_uint(seed))


def settings_name() -> str:
    name = os.environ.get("HPP_SETTINGS", "benchmark")
    if name not in ("benchmark", "defaults"):
        sys.exit(f"HPP_SETTINGS must be 'benchmark' or 'defaults', not {name!r}")
    return name


def apply_settings(problem, robot) -> str:
    """hpp_benchmark's steering, validation and projector unless HPP_SETTINGS=defaults;
    returns a line saying what C++ really uses (read back, not what was asked)."""
    from pyhpp.core import Dichotomy, Straight
    from pyhpp.manipulation import ProgressiveProjector

    name = settings_name()
    if name == "benchmark":
        problem.steeringMethod(Straight(problem))
        problem.pathValidation(Dichotomy(robot, 0))
        problem.pathProjector(ProgressiveProjector(problem.distance(), problem.steeringMethod(), 0.01))
    return (f"# settings: {name} projector={type(problem.pathProjector()).__name__} "
            f"validation={type(problem.pathValidation()).__name__}")


def load_ur3(robot, name: str, placement) -> None:
    """A UR3 + gripper (example-robot-data) named ``name`` at ``placement`` (a pinocchio
    SE3), anchored, with :data:`UR3_BOUNDS`."""
    from pyhpp.manipulation import urdf

    urdf.loadModel(robot, 0, name, "anchor", UR3_URDF, UR3_SRDF, placement)
    for joint, bounds in UR3_BOUNDS.items():
        robot.setJointBounds(f"{name}/{joint}", bounds)


def apply_margins(problem, factory, robot, names, margin: float):
    """pyhpp's ``SecurityMargins``: ``margin`` between the bodies of ``names`` on every
    transition, 0 between a gripper and what it holds (and an object and its support)."""
    from pyhpp.manipulation.security_margins import SecurityMargins

    margins = SecurityMargins(problem, factory, list(names), robot)
    margins.defaultMargin = margin
    margins.apply()
    return margins


def finish(problem, graph, robot, planner_kind: str, max_iter: int, timeout: float, q_init, q_goal, settings: str) -> dict:
    """Init and goal set, the graph handed to the problem, the planner made
    (:func:`make_planner`); prints the state and validity of both ends and returns what
    :func:`main` needs."""
    problem.initConfig(q_init)
    problem.addGoalConfig(q_goal)
    problem.constraintGraph(graph)
    planner = make_planner(problem, planner_kind, max_iter, timeout)
    for q, what in ((q_init, "init"), (q_goal, "goal")):
        print(f"# {what}: state {graph.getStateFromConfiguration(q)!r}, valid {problem.isConfigValid(q)}")
    return {"problem": problem, "graph": graph, "planner": planner, "q_init": q_init, "q_goal": q_goal,
            "settings": settings, "model": robot.model()}


def main(name: str, build, args) -> None:
    """Build the problem (``build()`` returns :func:`finish`'s dict), print the settings and
    the set-up time, then :func:`solve_runs` with ``args`` (:func:`common_arguments`)."""
    t0 = time.perf_counter()
    ctx = build()
    print(ctx["settings"])
    print(f"# problem={name} planner={args.planner} setup={time.perf_counter() - t0:.3f}s "
          f"PYTHONHASHSEED={os.environ.get('PYTHONHASHSEED')}")
    solve_runs(name, args.planner, ctx["planner"], ctx["problem"], ctx["graph"], ctx["q_init"], ctx["q_goal"],
               args.seed, args.runs, ctx["model"] if args.verify else None)


def comparison(*names: str):
    from pyhpp.constraints import ComparisonType, ComparisonTypes

    cts = ComparisonTypes()
    cts[:] = tuple(getattr(ComparisonType, n) for n in names)
    return cts


def make_planner(problem, kind: str, max_iter: int, timeout: float):
    """M-RRT (``mrrt``) or StatesPathFinder (``spf``, with the peer's inner-planner settings).
    ``timeout`` reaches M-RRT only: StatesPathFinder searches its whole state sequence in
    one step and never looks at it (the caller bounds the process instead)."""
    from pyhpp.manipulation import ManipulationPlanner, StatesPathFinder

    if kind == "mrrt":
        planner = ManipulationPlanner(problem)
        if timeout > 0:
            planner.timeOut(timeout)
    else:
        planner = StatesPathFinder(problem)
        problem.setParameter("StatesPathFinder/innerPlannerTimeOut", 0.0)
        problem.setParameter("StatesPathFinder/innerPlannerMaxIterations", 100)
        problem.setParameter("StatesPathFinder/nTriesUntilBacktrack", 3)
    planner.maxIterations(max_iter)
    return planner


def project(graph, state: str, q):
    """``q`` projected onto ``state`` (HPP's contacts keep a 1e-4 gap, so a pose written
    exactly on a surface is in no state until projected)."""
    import numpy as np

    ok, qp, err = graph.applyStateConstraints(graph.getState(state), np.asarray(q, dtype=float))
    if not ok:
        sys.exit(f"cannot project the configuration onto state {state!r} (error {err})")
    return np.array(qp)


def graph_sizes(graph) -> dict:
    names = list(graph.getStateNames())
    transitions = graph.getTransitions()
    waypoints = sum(1 for s in names if s.endswith(WAYPOINT_SUFFIXES))
    return {"n_states": len(names), "n_main_states": len(names) - waypoints, "n_waypoint_states": waypoints,
            "n_transitions": len(transitions),
            "n_waypoint_transitions": sum(1 for t in transitions if t.isWaypointTransition())}


def path_check(path, problem, model, step: float = 0.005) -> dict:
    """Samples ``path`` every ``step`` of its parameter: how many samples do not evaluate
    (no projection onto the path's constraints) or are invalid (collision, bounds), and the
    largest distance between consecutive samples (a path left unprojected on a closed
    chain jumps where the leaf's manifold bends away from the straight line). The distance is
    pinocchio's ``difference`` (tangent space), so that a quaternion turning into its
    opposite, the same rotation, is no jump; ``max_jump_at`` is its tangent index."""
    import numpy as np
    import pinocchio

    length = path.length()
    ts = np.append(np.arange(0.0, length, step), length)
    failed = invalid = 0
    previous, jump, where = None, 0.0, -1
    for t in ts:
        q, ok = path.eval(t)
        if not ok:
            failed += 1
            continue
        if not problem.isConfigValid(q)[0]:
            invalid += 1
        q = np.asarray(q)
        if previous is not None:
            d = np.abs(pinocchio.difference(model, previous, q))
            if d.max() > jump:
                jump, where = float(d.max()), int(d.argmax())
        previous = q
    return {"samples": len(ts), "eval_failed": failed, "invalid": invalid, "max_jump": round(jump, 4),
            "max_jump_at": where}


def solve_runs(problem_name: str, planner_kind: str, planner, problem, graph, q_init, q_goal,
               seed: int, runs: int, verify_model=None) -> dict:
    """Run the planner ``runs`` times; prints RUN lines and returns (and prints) the SUMMARY.
    With ``verify_model`` (the robot's pinocchio model) each path is checked after its
    timing (:func:`path_check`)."""
    sizes = graph_sizes(graph)
    results = []
    for i in range(runs):
        planner.roadmap().clear()
        problem.resetGoalConfigs()
        problem.initConfig(q_init)
        problem.addGoalConfig(q_goal)
        seed_rand(seed + i)
        t0 = time.perf_counter()
        run: dict = {"seed": seed + i, "success": True}
        path = None
        try:
            path = planner.solve()
        except Exception as e:  # HPP raises on its iteration and time limits
            run.update(success=False, error=str(e).splitlines()[0][:160] if str(e) else type(e).__name__)
        run["time_s"] = round(time.perf_counter() - t0, 4)
        if path is not None:
            run["path_length"] = round(path.length(), 4)
            if verify_model is not None:
                run["check"] = path_check(path, problem, verify_model)
        run["nodes"] = len(planner.roadmap().nodes())
        run["components"] = planner.roadmap().numberConnectedComponents()  # pyhpp does not list the edges
        results.append(run)
        print("RUN " + json.dumps(run), flush=True)
    times = [r["time_s"] for r in results if r["success"]]
    summary = {"problem": problem_name, "planner": planner_kind, "settings": settings_name(), "runs": runs,
               "successes": len(times), "success_rate": len(times) / max(1, runs), **sizes}
    if times:
        summary.update(t_min=min(times), t_median=statistics.median(times), t_mean=round(statistics.mean(times), 4),
                       t_max=max(times),
                       nodes_median=statistics.median(r["nodes"] for r in results if r["success"]))
    print("SUMMARY " + json.dumps(summary), flush=True)
    return summary


def common_arguments(ap) -> None:
    ap.add_argument("--seed", type=int, default=1, help="run i seeds rand() with seed + i (>= 1)")
    ap.add_argument("--runs", type=int, default=10)
    ap.add_argument("--planner", choices=["mrrt", "spf"], default="spf")
    ap.add_argument("--max-iter", type=int, default=5000)
    ap.add_argument("--timeout", type=float, default=0.0, help="planner.timeOut per run in s (M-RRT only; 0: none)")
    ap.add_argument("--verify", action="store_true", help="sample each solution path and check it (after the timing)")

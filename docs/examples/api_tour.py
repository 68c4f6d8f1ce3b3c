"""The Python API in one run: load a problem, look at its constraint graph, plan, save
and check the plan, execute it in MuJoCo, read the report. Run it from the repository's
root (``python docs/examples/api_tour.py [OUTPUT_DIR]``); ``docs/api.md`` explains each step."""

import sys
from pathlib import Path

import manipulation

out = Path(sys.argv[1] if len(sys.argv) > 1 else ".")

# 1. load: the file is read, validated and compiled; a mistake raises a ProblemError
#    whose message names the file, line and column (what `manip validate` prints)
problem = manipulation.load("problems/ur3_box_table.yaml")
summary = problem.summary()
print(f"{problem.path.name}: nq={summary['nq']}, grippers {list(summary['grippers'])}, "
      f"handles {list(summary['handles'])}")

# 2. graph: states, waypoint states and transitions, and the checks before planning
graph = problem.graph()
print(f"{len(graph.graph.main_states)} main states, {len(graph.graph.transitions)} transitions; "
      f"init state '{graph.state_at('init').name}'; {len(graph.errors)} check error(s)")
graph.save(out / "graph.dot")

# 3. plan: the planner, seed and timeout override the problem's planner settings
try:
    problem.plan(planner="rrt", seed=3, timeout=0.001)
except manipulation.PlanningFailed as e:  # exit code 3 in `manip plan`
    print(f"with 1 ms: {type(e).__name__} (exit code {e.exit_code})")
plan = problem.plan(planner="rrt", seed=3, timeout=60)
print(f"{len(plan.segments)} segments: " + ", ".join(s.transition for s in plan.segments[:3]) + ", ...")
plan.save(out / "plan.json")

# 4. check: the saved plan, read back and re-validated densely against its problem
again = manipulation.load_plan(out / "plan.json")
check = again.check()
print(f"check: {'valid' if check.valid else check.failures}")
check.raise_for_failures()

# 5. execute: one task stack per segment in MuJoCo; a failure is a report, not an exception
report = again.execute(vision=False, perturb=["box:0.002,0,0"])
print(f"execution: {'success' if report.success else 'failed'}; box ended "
      f"{1000 * report.final_errors()['box'][0]:.1f} mm from its goal")
report.save(out / "report.json")
report.raise_for_failure()  # ExecutionFailed (exit code 4) when it failed

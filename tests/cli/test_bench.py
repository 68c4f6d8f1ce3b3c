"""``manip bench plan``: lines and table, local processes and a local Ray cluster giving
the same plans, usage errors, Ctrl-C."""

from __future__ import annotations

import contextlib
import io
import json
from pathlib import Path

import pytest

from manipulation.cli import main
from manipulation.planning.bench import parse_seeds, summary_rows, summary_table

PROBLEMS = Path(__file__).resolve().parents[2] / "problems"
BOX = str(PROBLEMS / "ur3_box_table.yaml")
FIELDS = {"problem", "planner", "seed", "success", "time", "segments", "error"}
SUCCESS_FIELDS = FIELDS | {"solve_s"}  # the planner alone, as benchmarks/bench_planning.py times it


def lines_of(out: str) -> list[dict]:
    return [json.loads(x) for x in out.splitlines()]


def without_time(lines: list[dict]) -> list[dict]:
    return [{k: v for k, v in x.items() if k not in ("time", "solve_s")} for x in lines]


@pytest.fixture(scope="module")
def two_jobs() -> tuple[int, list[dict], str]:
    """Exit code, lines and stderr of a batch on 2 local processes (shared by the Ray test)."""
    out, err = io.StringIO(), io.StringIO()
    with contextlib.redirect_stdout(out), contextlib.redirect_stderr(err):
        code = main(["bench", "plan", BOX, "--seeds", "1-2", "--planners", "sequence", "rrt", "--jobs", "2"])
    return code, lines_of(out.getvalue()), err.getvalue()


def test_jobs_2_prints_a_line_per_run_then_the_table_on_stderr(two_jobs) -> None:
    code, lines, err = two_jobs
    assert code == 0
    assert [(x["planner"], x["seed"]) for x in lines] == [("sequence", 1), ("sequence", 2), ("rrt", 1), ("rrt", 2)]
    assert all(set(x) == SUCCESS_FIELDS and x["problem"] == BOX for x in lines)
    assert all(x["success"] and x["segments"] >= 3 and x["error"] is None and x["time"] > 0 for x in lines)
    assert all(0 < x["solve_s"] < x["time"] for x in lines)
    table = err.strip().splitlines()
    assert table[0].split() == ["problem", "planner", "runs", "success", "median", "s", "max", "s", "solve", "median", "s"]
    assert table[1].split()[:4] == [BOX, "sequence", "2", "100%"] and table[2].split()[1] == "rrt"


@pytest.fixture(scope="module")
def local_ray():
    """A Ray cluster of 2 CPUs started by this process, as a user's ``ray start --head``."""
    ray = pytest.importorskip("ray", reason="Ray is not installed: pip install -e \".[cluster]\"")
    ray.init(num_cpus=2, include_dashboard=False, log_to_driver=False)
    yield ray
    ray.shutdown()


@pytest.mark.slow
def test_a_local_ray_cluster_gives_the_same_plans(two_jobs, local_ray, capsys) -> None:
    code = main(["bench", "plan", BOX, "--seeds", "1-2", "--planners", "rrt", "--ray", "auto"])
    out = capsys.readouterr()
    assert code == 0
    local = [x for x in two_jobs[1] if x["planner"] == "rrt"]
    assert without_time(lines_of(out.out)) == without_time(local)  # a process per plan: OMPL seeded alike
    assert "100%" in out.err


@pytest.mark.slow
def test_bench_execute_on_2_processes_and_on_ray_agree(local_ray, capsys) -> None:
    args = ["bench", "execute", BOX, "--trials", "2", "--vision", "off", "--perturb-range", "0.001,0.5deg", "--seed", "1"]
    runs = []
    for where in (["--jobs", "2"], ["--ray", "auto"]):
        assert main([*args, *where]) == 0
        *trials, summary = lines_of(capsys.readouterr().out)
        assert [x["trial"] for x in trials] == [0, 1] and summary["vision_off"]["success_rate"] == 1.0
        runs.append([{k: v for k, v in x.items() if k != "wall_s"} for x in trials])
    assert runs[0] == runs[1]


def test_a_plan_that_fails_is_a_line_with_its_error(capsys) -> None:
    assert main(["bench", "plan", BOX, "--seeds", "3", "--timeout", "0.001"]) == 0
    (line,) = lines_of(capsys.readouterr().out)
    assert line["planner"] == "sequence"  # the problem's planner.planner
    assert line["success"] is False and line["segments"] is None
    assert line["error"]["type"] == "PlanningFailed" and "timeout" in line["error"]["message"]


@pytest.mark.parametrize("args, message", [
    (["--planners", "prm"], "'prm' is not a planner"),
    (["--seeds", "a-b"], "is not a list of seeds"),
    (["--ray", "auto", "--timeout", "-1"], "positive number of seconds"),
])
def test_usage_errors_exit_2_before_any_run(args: list[str], message: str, capsys) -> None:
    assert main(["bench", "plan", BOX, *args]) == 2
    out = capsys.readouterr()
    assert message in out.err and out.out == ""


def test_a_wrong_problem_file_stops_the_batch_located(problem_variant, capsys) -> None:
    bad = problem_variant("ur3_box_table", ("size: [0.04, 0.04, 0.04]", "size: [0.04, 0.04]"))
    assert main(["bench", "plan", BOX, str(bad), "--seeds", "1"]) == 2
    out = capsys.readouterr()
    assert f"{bad}:" in out.err and out.out == ""


def test_ctrl_c_exits_130_saying_how_far_it_got(monkeypatch, capsys) -> None:
    import manipulation.api as api

    def interrupted(*args, **kwargs):
        yield {"problem": BOX, "planner": "sequence", "seed": 1, "success": True, "time": 1.0, "segments": 8, "error": None}
        raise KeyboardInterrupt

    monkeypatch.setattr(api, "bench_plan", interrupted)
    assert main(["bench", "plan", BOX, "--seeds", "1-3"]) == 130
    out = capsys.readouterr()
    assert len(lines_of(out.out)) == 1
    assert "interrupted after 1 of 3 runs" in out.err and "workers were stopped" in out.err


def test_seeds_and_table() -> None:
    assert parse_seeds("1-3,7,2") == [1, 2, 3, 7]
    rows = summary_rows([{"problem": "p", "planner": "rrt", "success": s, "time": t, "solve_s": t / 10}
                         for s, t in ((True, 1.0), (True, 3.0), (False, 9.0), (True, 2.0))])
    assert rows == [{"problem": "p", "planner": "rrt", "runs": 4, "success_rate": 0.75, "median_s": 2.0, "max_s": 3.0,
                     "solve_median_s": 0.2}]
    assert summary_table(rows).splitlines()[1].split() == ["p", "rrt", "4", "75%", "2.00", "3.00", "0.200"]

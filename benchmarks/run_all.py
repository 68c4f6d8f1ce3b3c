#!/usr/bin/env python
"""Regenerates the tables of ``docs/benchmarks.md``: runs each benchmark, turns its JSON
lines into a Markdown table and replaces the page's block between
``<!-- table:NAME -->`` and ``<!-- /table -->`` with it, under a line giving the command, the
date and the machine (CPU, cores, load average when it started). The JSON lines are kept in
``benchmarks/results/NAME.jsonl``.

    python benchmarks/run_all.py [--quick] [--only planning scaling ...] [--page docs/benchmarks.md]
                                 [--from-results]

``--from-results`` rebuilds the tables from the kept lines (the first line of each file is
the header of its run). ``--quick`` runs few seeds (a check that everything runs, not figures to quote). A
benchmark that fails leaves its block as it was and is named on stderr; the exit code is
then 1. HPP's side runs where the HPP venv is (``HPP_VENV``, see ``hpp_runner.py``).
"""

from __future__ import annotations

import argparse
import datetime
import json
import os
import platform
import re
import subprocess
import sys
from collections.abc import Callable
from dataclasses import dataclass
from pathlib import Path

HERE = Path(__file__).resolve().parent
ROOT = HERE.parent
sys.path.insert(0, str(ROOT))
from manipulation.io import write_atomic  # noqa: E402


def _ms(s: float | None) -> str:
    if s is None:
        return "-"
    return f"{s * 1e3:.1f} ms" if s < 1 else f"{s:.2f} s"


def _hpp_cell(h: dict | None) -> str:
    if not h or h.get("error"):
        return "-" if not h else "error"
    cut = " (cut)" if h.get("cut_after_s") else ""
    return f"{h['success']}/{h['runs']}, {_ms(h.get('median_s'))}{cut}"


def planning_table(rows: list[dict]) -> str:
    out = ["| problem | planner | manip | HPP, benchmark settings | HPP, pyhpp defaults | ratio (vs faster HPP) |",
           "|---|---|---|---|---|---|"]
    for r in rows:
        h = r.get("hpp", {})
        best = h.get("best")
        cells = [_hpp_cell(h.get(s)) + (" *" if best == s else "") for s in ("benchmark", "defaults")]
        ratio = r.get("ratio_median")
        out.append(f"| {r['problem']} | {r['planner']} | {r['success']}/{r['runs']}, {_ms(r['median_s'])} | "
                   f"{cells[0]} | {cells[1]} | {ratio if ratio is not None else '-'} |")
    return "\n".join(out) + "\n\n`*`: the HPP settings compared with (the faster median among the most successes)."


def scaling_table(rows: list[dict]) -> str:
    by_n: dict[int, dict] = {}
    for r in rows:
        d = by_n.setdefault(r["n"], {})
        if r["tool"] == "manip":
            d.update(states=r["states"], main=r["main_states"], transitions=r["transitions"], compile=r["compile_s"],
                     graph=r.get("graph_s"))
            d[r["planner"]] = f"{r['success']}/{r['runs']}, {_ms(r['median_s'])}"
        else:
            d[f"{r['planner']}/{r['settings']}"] = f"{r['success']}/{r['runs']}, {_ms(r['median_s'])}" + (" *" if r.get("best") else "")
    out = ["| N | states (main) | transitions | compile (graph alone) | manip sequence | manip rrt | HPP SPF bench. / defaults | HPP M-RRT bench. / defaults |",
           "|---|---|---|---|---|---|---|---|"]
    for n, d in sorted(by_n.items()):
        out.append(f"| {n} | {d.get('states', '-')} ({d.get('main', '-')}) | {d.get('transitions', '-')} | "
                   f"{_ms(d.get('compile'))} ({_ms(d.get('graph'))}) | {d.get('sequence', '-')} | {d.get('rrt', '-')} | "
                   f"{d.get('spf/benchmark', '-')} / {d.get('spf/defaults', '-')} | "
                   f"{d.get('mrrt/benchmark', '-')} / {d.get('mrrt/defaults', '-')} |")
    return "\n".join(out) + "\n\nsuccesses/runs, median of the successful runs; `*`: HPP's faster settings."


def profile_table(rows: list[dict]) -> str:
    out = ["| row | plan() per run, profiled | set-up | projection | validation | timing | search "
           "| in solve_s: projection / validation (of which distance queries) / search |",
           "|---|---|---|---|---|---|---|---|"]
    pct = "{:.0%}".format
    for r in rows:
        if "shares" not in r or "planner" not in r:
            continue
        s, v = r["shares"], r["solve_shares"]
        out.append(f"| {r['problem']} {r['planner']} | {_ms(r['profiled_s_per_run'])} | {pct(s['setup'])} | "
                   f"{pct(s['projection'])} | {pct(s['validation'])} | {pct(s['timing'])} | {pct(s['search'])} | "
                   f"{pct(v['projection'])} / {pct(v['validation'])} ({pct(v['distance_queries'])}) / {pct(v['search'])} |")
    return "\n".join(out)


def _cell(v) -> str:
    if isinstance(v, float):
        return f"{v:.4g}"
    if isinstance(v, (dict, list)):
        return json.dumps(v)[:80]
    return str(v).replace("|", "\\|")  # a waypoint state's name has one


def _flat(row: dict) -> dict:
    """Nested dictionaries as ``outer.inner`` columns."""
    out = {}
    for k, v in row.items():
        if isinstance(v, dict):
            out.update({f"{k}.{ik}": iv for ik, iv in v.items()})
        else:
            out[k] = v
    return out


def generic_table(rows: list[dict]) -> str:
    """One table per kind of line (its ``bench`` key), a column per key."""
    groups: dict[str, list[dict]] = {}
    for r in rows:
        if r.get("bench") == "trial":
            continue  # robustness trials: their summary is the robustness line
        groups.setdefault(r.get("bench", ""), []).append(_flat(r))
    parts = []
    for _, g in groups.items():
        keys = list(dict.fromkeys(k for r in g for k in r))
        parts.append("\n".join(["| " + " | ".join(keys) + " |", "|" + "---|" * len(keys)]
                               + ["| " + " | ".join(_cell(r.get(k, "")) for k in keys) + " |" for r in g]))
    return "\n\n".join(parts)


@dataclass(frozen=True)
class Bench:
    command: tuple[str, ...]
    quick: tuple[str, ...]
    table: Callable[[list[dict]], str] = generic_table


BENCHES = {
    "planning": Bench(("bench_planning.py", "--runs", "20"), ("bench_planning.py", "--runs", "2", "--timeout", "30"),
                      planning_table),
    "scaling": Bench(("bench_scaling.py", "--seeds", "10", "--plot", "docs/images/scaling.png"),
                     ("bench_scaling.py", "--seeds", "2", "--timeout", "20", "--n", "2", "3", "--plot", "docs/images/scaling.png"),
                     scaling_table),
    "profiles": Bench(("profile_planning.py", "--runs", "5", "--projection", "--rows", "ur3_box_table:sequence",
                       "ur3_box_table:rrt", "ur3_spheres:sequence", "ur3_spheres:rrt", "dual_arm_handover:sequence",
                       "dual_arm_carry:sequence"),
                      ("profile_planning.py", "--runs", "1"), profile_table),
    "projection": Bench(("bench_projection.py", "--rounds", "3"), ("bench_projection.py", "--n", "50")),
    "clearance": Bench(("bench_clearance.py", "--runs", "5"), ("bench_clearance.py", "--runs", "1")),
    "controller": Bench(("bench_controller.py",), ("bench_controller.py", "--steps", "200")),
    "vision": Bench(("bench_vision.py",), ("bench_vision.py", "--frames", "20", "--seconds", "1")),
    "execution": Bench(("bench_execution.py", "--trials", "20"), ("bench_execution.py", "--trials", "2", "--seconds", "1")),
}


def machine() -> str:
    cpu = platform.processor() or platform.machine()
    try:
        cpu = next(x.split(":", 1)[1].strip() for x in Path("/proc/cpuinfo").read_text().splitlines() if x.startswith("model name"))
    except (OSError, StopIteration):
        pass
    load = ", ".join(f"{x:.1f}" for x in os.getloadavg())
    return f"{cpu}, {os.cpu_count()} cores, load average {load} at the start"


def run(name: str, quick: bool) -> tuple[str, list[dict]]:
    b = BENCHES[name]
    args = b.quick if quick else b.command
    env = {**os.environ, "PYTHONPATH": str(ROOT) + os.pathsep + os.environ.get("PYTHONPATH", ""),
           "MUJOCO_GL": os.environ.get("MUJOCO_GL", "egl")}
    if name == "projection" and "HPP_VENV" in os.environ:
        import hpp_runner

        env.setdefault("HPP_PEER_DIR", str(hpp_runner.default_peer()))
    header = (f"`python benchmarks/{' '.join(args)}`, {datetime.date.today().isoformat()}, {machine()}"
              + (" (quick mode: few seeds)" if quick else ""))
    proc = subprocess.run([sys.executable, str(HERE / args[0]), *args[1:]], capture_output=True, text=True, cwd=ROOT, env=env)
    rows = [json.loads(x) for x in proc.stdout.splitlines() if x.startswith("{")]
    if proc.returncode != 0 or not rows:
        raise RuntimeError(f"{name}: exit {proc.returncode}: {proc.stderr.strip()[-400:]}")
    write_atomic(HERE / "results" / f"{name}.jsonl", f"# {header}\n{proc.stdout}")
    return header, rows


def saved(name: str) -> tuple[str, list[dict]]:
    """The header and rows of the last run kept in ``results/NAME.jsonl``."""
    path = HERE / "results" / f"{name}.jsonl"
    if not path.exists():
        raise RuntimeError(f"{name}: no {path.relative_to(ROOT)}; run it first")
    lines = path.read_text().splitlines()
    header = lines[0][2:] if lines and lines[0].startswith("# ") else f"`python benchmarks/{' '.join(BENCHES[name].command)}`"
    return header, [json.loads(x) for x in lines if x.startswith("{")]


def replace_block(page: str, name: str, text: str) -> str:
    pattern = re.compile(rf"(<!-- table:{re.escape(name)} -->\n).*?(<!-- /table -->)", re.S)
    if not pattern.search(page):
        raise KeyError(f"the page has no block '<!-- table:{name} -->' ... '<!-- /table -->'")
    return pattern.sub(lambda m: m.group(1) + text + "\n" + m.group(2), page, count=1)


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("--quick", action="store_true")
    ap.add_argument("--only", nargs="+", choices=sorted(BENCHES), default=sorted(BENCHES))
    ap.add_argument("--page", type=Path, default=ROOT / "docs" / "benchmarks.md")
    ap.add_argument("--from-results", action="store_true", help="rebuild the tables from results/*.jsonl, running nothing")
    args = ap.parse_args()
    (HERE / "results").mkdir(exist_ok=True)
    failed = []
    for name in args.only:
        try:
            header, rows = saved(name) if args.from_results else run(name, args.quick)
        except RuntimeError as e:
            print(e, file=sys.stderr)
            failed.append(name)
            continue
        page = args.page.read_text()
        write_atomic(args.page, replace_block(page, name, f"{header}\n\n{BENCHES[name].table(rows)}\n"))
        print(f"{name}: {len(rows)} lines, table updated", file=sys.stderr)
    sys.exit(1 if failed else 0)


if __name__ == "__main__":
    main()

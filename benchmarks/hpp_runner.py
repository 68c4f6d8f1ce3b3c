"""Runs HPP's side of a benchmark (a script of ``benchmarks/hpp/`` or of the HPP peer
folder, in the HPP venv) under both of HPP's settings, and compares our figures with the
faster of the two.

A script prints one ``RUN {json}`` line per run; the summary is computed here from those
lines, so that a run cut short (StatesPathFinder never stops on its own, the process is
killed at the budget) still reports the runs it finished.
"""

from __future__ import annotations

import json
import os
import statistics
import subprocess
from dataclasses import dataclass
from pathlib import Path

OURS = Path(__file__).resolve().parent / "hpp"
HPP_SETTINGS = ("benchmark", "defaults")  # hpp_benchmark's settings, pyhpp's defaults
HPP_PLANNER = {"sequence": "spf", "rrt": "mrrt"}


def default_venv() -> Path:
    return Path(os.environ.get("HPP_VENV", Path.home() / ".cache" / "manip-peers" / "hpp"))


def default_peer() -> Path:
    """The HPP peer scripts: ``HPP_PEER_DIR``, else the first ``shared/peers/hpp`` found in a
    folder above the checkout (a checkout may sit one or more levels below it)."""
    if "HPP_PEER_DIR" in os.environ:
        return Path(os.environ["HPP_PEER_DIR"])
    here = Path(__file__).resolve()
    found = (d / "shared" / "peers" / "hpp" for d in here.parents[1:])
    return next((d for d in found if d.is_dir()), here.parents[2] / "shared" / "peers" / "hpp")


@dataclass(frozen=True)
class HppScript:
    """One problem's HPP side: ``script`` in ``benchmarks/hpp`` (``peer=False``) or in the
    peer folder, with its extra arguments; ``timeout_flag`` names its M-RRT time-out
    option, None where it has none."""

    script: str
    args: tuple[str, ...] = ()
    peer: bool = False
    timeout_flag: str | None = "--timeout"

    def path(self, peer_dir: Path) -> Path:
        return (peer_dir if self.peer else OURS) / self.script


def time_stats(times: list[float]) -> dict:
    """Median and max of the successful runs' times (None when there is none)."""
    return {"median_s": round(statistics.median(times), 4) if times else None,
            "max_s": round(max(times), 4) if times else None}


def summarize(runs: list[dict]) -> dict:
    times = [r["time_s"] for r in runs if r.get("success")]
    return {"success": len(times), "runs": len(runs), **time_stats(times)}


def parse_runs(text: str) -> tuple[list[dict], dict | None]:
    runs = [json.loads(x[4:]) for x in text.splitlines() if x.startswith("RUN ")]
    summary = next((json.loads(x[8:]) for x in text.splitlines() if x.startswith("SUMMARY ")), None)
    return runs, summary


def run_hpp(side: HppScript, planner: str, runs: int, timeout: float, settings: str,
            venv: Path | None = None, peer_dir: Path | None = None, first_seed: int = 1) -> dict:
    """HPP's figures for ``planner`` (ours: ``sequence`` or ``rrt``) with ``settings``,
    seeds ``first_seed`` on (``times``: the solve time of each successful run). The
    process gets ``timeout`` per run (plus its set-up); runs it did not finish count as
    failures. A run that kills HPP's process (a segfault in its solver) is a failed run
    too (``crashed``: how many), and the seeds after it run in a new process."""
    venv, peer_dir = venv or default_venv(), peer_dir or default_peer()
    script = side.path(peer_dir)
    python = venv / "bin" / "python"
    if not python.exists() or not script.exists():
        return {"error": f"missing {python if not python.exists() else script}"}
    done: list[dict] = []
    summary, crashed, seed = None, 0, first_seed
    while seed < first_seed + runs:
        n = first_seed + runs - seed
        cmd = [str(python), str(script), *side.args, "--seed", str(seed), "--runs", str(n), "--planner", HPP_PLANNER[planner]]
        if planner == "rrt" and side.timeout_flag:
            cmd += [side.timeout_flag, str(timeout)]
        budget = 60 + n * timeout * 1.5
        try:
            proc = subprocess.run(cmd, capture_output=True, text=True, timeout=budget, cwd=script.parent,
                                  env={**os.environ, "HPP_SETTINGS": settings})
        except subprocess.TimeoutExpired as e:
            out = e.stdout.decode() if isinstance(e.stdout, bytes) else (e.stdout or "")
            done += parse_runs(out)[0]
            row = summarize(done + [{"success": False}] * (runs - len(done)))
            return {**row, "times": _times(done), "cut_after_s": round(budget), **({"crashed": crashed} if crashed else {})}
        except OSError as e:
            return {"error": str(e)}
        part, summary = parse_runs(proc.stdout)
        done += part
        if proc.returncode >= 0:
            if not done:
                return {"error": "no RUN line", "tail": proc.stdout[-300:]}
            break
        crashed += 1  # the next seed killed the process: a failure, then on from the one after
        done.append({"success": False})
        seed += len(part) + 1
    row = summarize(done + [{"success": False}] * (runs - len(done)))
    row["times"] = _times(done)
    if summary:
        row.update({k: summary[k] for k in ("n_states", "n_transitions") if k in summary})
    if crashed:
        row["crashed"] = crashed
    return row


def _times(done: list[dict]) -> list[float]:
    return [r["time_s"] for r in done if r.get("success")]


def hpp_both(side: HppScript, planner: str, runs: int, timeout: float, **where) -> dict:
    """HPP under both settings, and which one we compare with: the faster median among
    those with the most successes (a user picks the faster tool that works)."""
    by = {s: run_hpp(side, planner, runs, timeout, s, **where) for s in HPP_SETTINGS}
    return with_best(by)


def with_best(by: dict[str, dict]) -> dict:
    best = best_settings(by)
    return {**by, "best": best} if best else by


def merged(parts: list[dict]) -> dict:
    """One row of HPP's figures from rows of consecutive seed chunks (``run_hpp``)."""
    if any("error" in p for p in parts):
        return next(p for p in parts if "error" in p)
    times = [t for p in parts for t in p["times"]]
    row = {"success": len(times), "runs": sum(p["runs"] for p in parts), **time_stats(times), "times": times}
    if any("crashed" in p for p in parts):
        row["crashed"] = sum(p.get("crashed", 0) for p in parts)
    row.update({k: parts[0][k] for k in ("n_states", "n_transitions") if k in parts[0]})
    return row


def best_settings(by: dict[str, dict]) -> str | None:
    """The settings with the most successes, the faster median among those; None when none succeeded."""
    ok = {s: r for s, r in by.items() if r.get("median_s") is not None}
    if not ok:
        return None
    most = max(r["success"] for r in ok.values())
    return min((s for s, r in ok.items() if r["success"] == most), key=lambda s: ok[s]["median_s"])


def compare(ours: dict, hpp: dict) -> dict:
    """Ratio of medians (ours / HPP's best; below 1 is faster) and whether our success
    is at least HPP's."""
    best = hpp.get(hpp.get("best", ""), {})
    if not best or ours.get("median_s") is None:
        return {}
    return {"ratio_median": round(ours["median_s"] / best["median_s"], 2),
            "success_at_least_hpp": ours["success"] * best["runs"] >= best["success"] * ours["runs"]}

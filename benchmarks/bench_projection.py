#!/usr/bin/env python
"""Projection speed and success on each state of the bundled problems, side by side with
HPP's ``bench_hpp_projection.py`` (peer scripts of HPP 9.0.2) on the same configurations.

usage: python benchmarks/bench_projection.py [--problems ur3_spheres panda_box ur3_box_table]
           [--n 300] [--seed 1] [--rounds 1] [--configs Q.npy] [--save-configs DIR]
           [--hpp-venv DIR] [--hpp-dir DIR]

prints one JSON line per state:
{peer, problem, state, n, success_rate, t_median_us, t_p95_us, iterations_median} and, where
HPP ran the same state, {hpp_success_rate, hpp_t_median_us, hpp_t_p95_us, ratio_median,
ratio_p95} (ours / HPP's). The states are the compiled graph's, built as the planners build
them (``manipulation.planning.numerical``); each configuration is projected with
``ConstraintSet.project`` and timed alone (wall clock, as HPP's script times
``graph.applyStateConstraints`` from Python).

HPP runs when ``--hpp-venv`` (or ``$HPP_VENV``) and ``--hpp-dir`` (or ``$HPP_PEER_DIR``, the
folder of ``bench_hpp_projection.py``) are given, on ur3_spheres (the peer's script) and
romeo_placard (``hpp/bench_hpp_romeo_projection.py``, on the peer's problem script): the
configurations go to it as an ``.npy`` file, with the joint layout for romeo (HPP keeps the
finger joints this project removes). With ``--rounds R``
HPP and this project alternate R times and each keeps, per state, its best median and p95
(the least disturbed round of a shared machine).

Configurations: ur3_spheres draws as HPP's script does, draw for draw (arm uniform in
[-pi, 4] x [-pi, 0] x [-2.6, 2.6] x [-2 pi, 2 pi]^3, each sphere uniform in x, y in
[-0.4, 0.4], z in [0, 0.4], random unit quaternion); the other problems draw the robot
joints uniformly in their bounds and each object uniformly within 0.3 m of its initial
x, y and 0 to 0.4 m above it, with a random unit quaternion.
"""

from __future__ import annotations

import argparse
import json
import os
import subprocess
import sys
import tempfile
import time
from pathlib import Path

import numpy as np

from manipulation.graph import compile_graph
from manipulation.planning.numerical import GraphConstraints
from manipulation.scene import build_scene
from manipulation.spec import load_problem

PROBLEMS = Path(__file__).resolve().parents[1] / "problems"
HPP_PROBLEMS = ("ur3_spheres", "romeo_placard")
# the HPP script of each problem, and whether it lives in the peer's folder (else in
# benchmarks/hpp/, run in the peer's folder: it imports the peer's problem script)
HPP_SCRIPTS = {"ur3_spheres": "bench_hpp_projection.py",
               "romeo_placard": str(Path(__file__).resolve().parent / "hpp" / "bench_hpp_romeo_projection.py")}


def shoot_ur3_spheres(rng: np.random.Generator, scene) -> np.ndarray:
    """HPP's script's sampler, draw for draw."""
    lo = np.array([-np.pi, -np.pi, -2.6, -2 * np.pi, -2 * np.pi, -2 * np.pi])
    hi = np.array([4.0, 0.0, 2.6, 2 * np.pi, 2 * np.pi, 2 * np.pi])
    q = list(rng.uniform(lo, hi))
    for _ in range(2):
        quat = rng.normal(size=4)
        quat /= np.linalg.norm(quat)
        q += list(rng.uniform([-0.4, -0.4, 0.0], [0.4, 0.4, 0.4])) + list(quat)
    return np.array(q)


def shoot_around_init(rng: np.random.Generator, scene) -> np.ndarray:
    """Robot joints uniform in their bounds, objects near their initial pose."""
    model = scene.model
    q = np.array(scene.q_init, dtype=float)
    for j in model.joints[1:]:
        i = j.idx_q
        if j.shortname() == "JointModelFreeFlyer":
            x0 = q[i : i + 3]
            q[i : i + 3] = rng.uniform(x0 + [-0.3, -0.3, 0.0], x0 + [0.3, 0.3, 0.4])
            quat = rng.normal(size=4)
            q[i + 3 : i + 7] = quat / np.linalg.norm(quat)
        else:
            lo = model.lowerPositionLimit[i : i + j.nq]
            hi = model.upperPositionLimit[i : i + j.nq]
            q[i : i + j.nq] = rng.uniform(lo, hi)
    return q


SHOOTERS = {"ur3_spheres": shoot_ur3_spheres}


def configurations(problem: str, scene, n: int, seed: int, path: str | None) -> np.ndarray:
    if path:
        return np.load(path)
    rng = np.random.default_rng(seed)
    shoot = SHOOTERS.get(problem, shoot_around_init)
    return np.array([shoot(rng, scene) for _ in range(n)])


def time_states(sets: dict, Q: np.ndarray) -> dict[str, dict]:
    """Per state: success rate, median and p95 time (us), median iterations."""
    out = {}
    for name, cs in sets.items():
        ok, ts, its = 0, [], []
        for q in Q:
            t0 = time.perf_counter()
            res = cs.project(q)
            ts.append(time.perf_counter() - t0)
            ok += res.success
            its.append(res.iterations)
        ts = np.array(ts) * 1e6
        out[name] = dict(success_rate=round(ok / len(Q), 4),
                         t_median_us=round(float(np.median(ts)), 1),
                         t_p95_us=round(float(np.percentile(ts, 95)), 1),
                         iterations_median=float(np.median(its)))
    return out


def joint_layout(scene) -> list[list]:
    """``[name, idx_q, nq]`` of every joint: what HPP's side maps the values by."""
    return [[scene.model.names[i], j.idx_q, j.nq] for i, j in enumerate(scene.model.joints) if i > 0]


def run_hpp(venv: str, folder: str, problem: str, configs: Path, joints: Path) -> dict[str, dict]:
    """HPP's projection of the configurations in ``configs``, per state."""
    cmd = [str(Path(venv) / "bin" / "python"), HPP_SCRIPTS[problem], "--configs", str(configs)]
    if problem != "ur3_spheres":
        cmd += ["--joints", str(joints)]
    done = subprocess.run(cmd, cwd=folder, capture_output=True, text=True, check=True)
    out = {}
    for line in done.stdout.splitlines():
        line = line.strip()
        if line.startswith("{"):
            row = json.loads(line)
            out[row["state"]] = row
    return out


def best(rounds: list[dict[str, dict]]) -> dict[str, dict]:
    """Per state, the first round's rates with the smallest median and p95 over rounds."""
    out = {}
    for name, row in rounds[0].items():
        row = dict(row)
        row["t_median_us"] = min(r[name]["t_median_us"] for r in rounds)
        row["t_p95_us"] = min(r[name]["t_p95_us"] for r in rounds)
        out[name] = row
    return out


def bench_problem(problem: str, a: argparse.Namespace, hpp: tuple[str, str] | None) -> None:
    scene = build_scene(load_problem(PROBLEMS / f"{problem}.yaml"))
    graph = compile_graph(scene)
    gc = GraphConstraints.of(scene, graph)
    sets = {s.name: gc.state(s.name) for s in graph.states}
    configs = a.configs if problem == "ur3_spheres" else None
    Q = configurations(problem, scene, a.n, a.seed, configs)
    with tempfile.TemporaryDirectory() as tmp:
        path = Path(a.save_configs or tmp) / f"{problem}.npy"
        path.parent.mkdir(parents=True, exist_ok=True)
        np.save(path, Q)
        joints = path.with_suffix(".joints.json")
        joints.write_text(json.dumps(joint_layout(scene)))
        ours, theirs = [], []
        for _ in range(a.rounds):
            if hpp and problem in HPP_PROBLEMS:
                theirs.append(run_hpp(*hpp, problem, path, joints))
            ours.append(time_states(sets, Q))
    ours = best(ours)
    theirs = best(theirs) if theirs else {}
    for name, row in ours.items():
        line = dict(peer="manip", problem=problem, state=name, n=len(Q), **row)
        if name in theirs:
            h = theirs[name]
            line.update(hpp_success_rate=h["success_rate"], hpp_t_median_us=h["t_median_us"],
                        hpp_t_p95_us=h["t_p95_us"],
                        ratio_median=round(row["t_median_us"] / h["t_median_us"], 2),
                        ratio_p95=round(row["t_p95_us"] / h["t_p95_us"], 2))
        print(json.dumps(line), flush=True)


def main() -> None:
    ap = argparse.ArgumentParser()
    ap.add_argument("--problems", nargs="+", default=["ur3_spheres", "panda_box", "ur3_box_table"])
    ap.add_argument("--n", type=int, default=300)
    ap.add_argument("--seed", type=int, default=1)
    ap.add_argument("--rounds", type=int, default=1)
    ap.add_argument("--configs", help="an (n, 20) .npy array of ur3_spheres configurations")
    ap.add_argument("--save-configs", help="folder to keep the configurations in (PROBLEM.npy)")
    ap.add_argument("--hpp-venv", default=os.environ.get("HPP_VENV"))
    ap.add_argument("--hpp-dir", default=os.environ.get("HPP_PEER_DIR"),
                    help="folder of HPP's bench_hpp_projection.py")
    a = ap.parse_args()
    hpp = (a.hpp_venv, a.hpp_dir) if a.hpp_venv and a.hpp_dir else None
    if hpp is None:
        print("HPP not run: give --hpp-venv and --hpp-dir (or HPP_VENV and HPP_PEER_DIR)",
              file=sys.stderr)
    for problem in a.problems:
        bench_problem(problem, a, hpp)


if __name__ == "__main__":
    main()

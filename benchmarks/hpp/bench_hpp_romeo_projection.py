#!/usr/bin/env python
"""HPP's projection onto each state of romeo-placard (``graph.applyStateConstraints``), on
configurations given by this project's ``bench_projection.py``, so that both projectors
run on the same ones.

usage (the HPP peer venv's python, run in the peer's folder, which holds
``bench_hpp_romeo_placard.py``):

    $HPP_VENV/bin/python .../bench_hpp_romeo_projection.py --configs Q.npy --joints J.json

``Q.npy``: an (n, nq) array in this project's order; ``J.json``: ``[[joint name, idx_q,
nq], ...]`` of this project's model, so that each value goes to the HPP joint of the same
name (HPP keeps the finger joints this project removes: they stay at the reference
posture, and HPP's locked-joint constraints set them). Prints one JSON line per state:
``{peer, problem, state, n, success_rate, t_median_us, t_p95_us}``.
"""

import os
import sys

sys.path.insert(0, os.getcwd())  # the peer's folder: its romeo-placard script and _repro

from _repro import ensure_hash_seed, seed_hpp  # noqa: E402

ensure_hash_seed()

import argparse  # noqa: E402
import json  # noqa: E402
import time  # noqa: E402

import numpy as np  # noqa: E402

import bench_hpp_romeo_placard as R  # noqa: E402


def to_hpp(robot, q_ref: np.ndarray, Q: np.ndarray, joints: list) -> np.ndarray:
    """Each row of ``Q`` in HPP's configuration order, joint by joint name."""
    model = robot.model()
    rank = {model.names[i]: model.joints[i].idx_q for i in range(1, model.njoints)}
    out = np.tile(q_ref, (len(Q), 1))
    for name, i, nq in joints:
        if name in rank:
            out[:, rank[name]:rank[name] + nq] = Q[:, i:i + nq]
    return out


def main() -> None:
    ap = argparse.ArgumentParser()
    ap.add_argument("--configs", required=True)
    ap.add_argument("--joints", required=True)
    ap.add_argument("--seed", type=int, default=1)
    a = ap.parse_args()
    ctx = R.build("spf", 100, 0.0)
    graph, robot = ctx["graph"], ctx["robot"]
    seed_hpp(a.seed)
    with open(a.joints) as f:
        joints = json.load(f)
    Q = to_hpp(robot, np.array(ctx["q_init"]), np.load(a.configs), joints)
    for name in graph.getStateNames():
        state = graph.getState(name)
        ok, ts = 0, []
        for q in Q:
            t0 = time.perf_counter()
            res = graph.applyStateConstraints(state, q)
            ts.append(time.perf_counter() - t0)
            ok += bool(res[0])
        ts = np.array(ts) * 1e6
        print(json.dumps(dict(peer="hpp", problem="romeo_placard", state=name, n=len(Q),
                              success_rate=round(ok / len(Q), 4),
                              t_median_us=round(float(np.median(ts)), 1),
                              t_p95_us=round(float(np.percentile(ts, 95)), 1))), flush=True)


if __name__ == "__main__":
    main()

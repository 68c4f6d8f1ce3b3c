#!/usr/bin/env python
"""Is a box the recovery could not plan for out of the arm's reach? An offline oracle of
infeasible draws for bench_recovery.py's result lines.

usage: python benchmarks/grasp_reach.py PROBLEM.yaml IN.jsonl -o OUT.jsonl [--max-solutions 8] [--starts 300]

For each line of a recovery run stopped as ``planning_failed`` with the objects'
``final_poses`` (the simulator's truth at the stop), every grasp of each object by each
gripper is examined at that pose: the inverse kinematics of the gripper frame onto the
handle frame (the grasp) and onto the pregrasp (backed off by the handle's and the
gripper's clearances along its approach axis, as the planner's), solved from ``--starts`` random starts with the joints taken
modulo 2 pi, the distinct solutions collected, each mapped into the joint limits in
every way it can be, and kept if collision-free (without the security margin: the
recovery's last try plans without it). Every plan of the grasp passes through both, so
a grasp with no kept configuration at either cannot be made.

That is a proof only when the solutions found are all there are: the line is marked
``unreachable_grasp`` when, for every grasp, the pose with no kept configuration had
``--max-solutions`` distinct solutions found, the most the arm's kinematics allows (8 for
an arm whose last three axes and whose second and third are arranged as a UR's: three
parallel axes); otherwise the draw is left as it was (``reach`` says what was found).
Only for a gripper on an arm of six one-degree-of-freedom joints.

A pose may also have no solution at all, which no count of solutions found can prove.
For an arm arranged as a UR (the second axis perpendicular to the first, the second,
third and fourth parallel, the fifth and sixth meeting at a wrist point), that point
stays at the constant distance d4 (the shoulder offset, 112 mm on the UR3) from the
first axis along the second one, whatever the joints, so it never comes nearer the
first axis than d4; it is fixed in the gripper frame (it lies on the sixth axis). A
grasp or pregrasp that puts it nearer has no inverse kinematics solution: the line is
marked too (``inner_cylinder`` in ``reach``). The structure and d4 are measured on the
model at random configurations, never assumed.
"""

from __future__ import annotations

import argparse
import itertools
import json
import sys
from pathlib import Path

import numpy as np
import pinocchio as pin

DISTINCT = 1e-6  # rad between two solutions taken as one
TOLERANCE = 1e-10  # norm of the pose error of a solution
STRUCTURE = 1e-9  # m or rad: how exactly the arm must be arranged as a UR for the inner cylinder to hold


def _solve(model, data, frame: int, joints: np.ndarray, q: np.ndarray, target: pin.SE3) -> np.ndarray | None:
    """Damped Gauss-Newton on the frame's pose error, the ``joints`` of ``q`` moving."""
    q = q.copy()
    for _ in range(200):
        pin.framesForwardKinematics(model, data, q)
        e = pin.log6(data.oMf[frame].actInv(target)).vector
        if np.linalg.norm(e) < TOLERANCE:
            return q[joints]
        J = pin.computeFrameJacobian(model, data, q, frame, pin.LOCAL)[:, joints]
        q[joints] += np.clip(np.linalg.solve(J.T @ J + 1e-8 * np.eye(len(joints)), J.T @ e), -0.5, 0.5)
    return None


def _solutions(scene, frame: int, joints: np.ndarray, q: np.ndarray, target: pin.SE3, starts: int) -> list[np.ndarray]:
    data = scene.model.createData()
    rng = np.random.default_rng(0)
    found: list[np.ndarray] = []
    for _ in range(starts):
        q0 = q.copy()
        q0[joints] = rng.uniform(-np.pi, np.pi, len(joints))
        x = _solve(scene.model, data, frame, joints, q0, target)
        if x is None:
            continue
        x = (x + np.pi) % (2 * np.pi) - np.pi
        if not any(np.max(np.abs((x - y + np.pi) % (2 * np.pi) - np.pi)) < DISTINCT for y in found):
            found.append(x)
    return found


def _kept(scene, joints: np.ndarray, q: np.ndarray, solutions: list[np.ndarray], free) -> int:
    """Configurations within the joint limits (each solution shifted by 2 pi k as they
    allow) that ``free`` accepts."""
    lo, hi = scene.model.lowerPositionLimit[joints], scene.model.upperPositionLimit[joints]
    kept = 0
    for x in solutions:
        ways = [[v + 2 * np.pi * n for n in range(-2, 3) if lo[k] - 1e-9 <= v + 2 * np.pi * n <= hi[k] + 1e-9]
                for k, v in enumerate(x)]
        for combo in itertools.product(*ways):
            c = q.copy()
            c[joints] = combo
            kept += bool(free(c))
    return kept


def _axes(scene, data, q: np.ndarray, joints: list[int]) -> list[tuple[np.ndarray, np.ndarray]]:
    """(unit direction, a point) of each of ``joints``' axes (velocity indices) in the world at ``q``."""
    model = scene.model
    pin.computeJointJacobians(model, data, q)
    pin.updateFramePlacements(model, data)
    out = []
    for v in joints:
        j = next(k for k in range(1, model.njoints) if model.joints[k].idx_v == v)
        a = pin.getJointJacobian(model, data, j, pin.WORLD)[3:, v]
        out.append((a / np.linalg.norm(a), data.oMi[j].translation.copy()))
    return out


def _meeting_point(a: tuple[np.ndarray, np.ndarray], b: tuple[np.ndarray, np.ndarray]) -> np.ndarray | None:
    """Where two axis lines meet, or None if they do not."""
    (u, p), (v, r) = a, b
    w0, uv = p - r, float(u @ v)
    den = 1.0 - uv * uv
    if den < STRUCTURE:
        return None
    s, t = (uv * (v @ w0) - u @ w0) / den, ((v @ w0) - uv * (u @ w0)) / den
    x, y = p + s * u, r + t * v
    return x if np.linalg.norm(x - y) < STRUCTURE else None


def inner_cylinder(scene, q: np.ndarray, frame: int, joints: list[int], samples: int = 5) -> tuple[float, np.ndarray, tuple] | None:
    """(d4, the wrist point in the ``frame``, the first axis) of a UR-arranged arm (module
    docstring), measured at ``samples`` random configurations; None if the arm is not so
    arranged or d4 is not the same at each."""
    data = scene.model.createData()
    rng = np.random.default_rng(1)
    found = []
    for _ in range(samples):
        c = q.copy()
        c[joints] = rng.uniform(-np.pi, np.pi, len(joints))
        ax = _axes(scene, data, c, joints)
        w = _meeting_point(ax[4], ax[5])
        perpendicular = abs(ax[0][0] @ ax[1][0]) < STRUCTURE
        parallel = all(np.linalg.norm(np.cross(ax[1][0], ax[k][0])) < STRUCTURE for k in (2, 3))
        if w is None or not perpendicular or not parallel:
            return None
        found.append((abs(float((w - ax[0][1]) @ ax[1][0])), data.oMf[frame].actInv(w), ax[0]))
    d4, local, first = found[0]
    if any(abs(x[0] - d4) > STRUCTURE or np.linalg.norm(x[1] - local) > STRUCTURE for x in found):
        return None
    return d4, local, first


def _from_axis(point: np.ndarray, axis: tuple[np.ndarray, np.ndarray]) -> float:
    u, p = axis
    r = point - p
    return float(np.linalg.norm(r - (r @ u) * u))


def reach(scene, q: np.ndarray, obj: str, max_solutions: int, starts: int) -> dict:
    """For each grasp of ``obj`` at ``q``: solutions found and kept at the grasp and the
    pregrasp, and whether it is proven impossible."""
    from manipulation.execution.viewpoint import moving_joints
    from manipulation.planning.validation.segment import SegmentValidator

    free = SegmentValidator(scene, scene.problem.planner.collision_step).is_free
    joints = moving_joints(scene)
    data = scene.model.createData()
    pin.framesForwardKinematics(scene.model, data, q)
    out = {}
    for h, handle in scene.handles.items():
        if handle.object != obj:
            continue
        for g, gripper in scene.grippers.items():
            chain = [k for k in joints if k < scene.robot_slice().stop]
            if gripper.on_object or len(chain) != 6:
                continue
            at = data.oMf[handle.frame_id]
            back = handle.clearance + gripper.clearance  # as the planner's pregrasp (constraints/transformation.py)
            poses = {"grasp": at, "pregrasp": at * pin.SE3(np.eye(3), np.array([-back, 0.0, 0.0]))}
            cylinder = inner_cylinder(scene, q, gripper.frame_id, chain)
            row = {}
            for name, target in poses.items():
                sols = _solutions(scene, gripper.frame_id, np.asarray(chain), q, target, starts)
                row[name] = {"solutions": len(sols), "kept": _kept(scene, np.asarray(chain), q, sols, free)}
                if cylinder is not None:
                    d4, wrist, first = cylinder
                    row[name]["wrist_from_first_axis"] = _from_axis(target.act(wrist), first)
                    row[name]["inner_cylinder"] = row[name]["wrist_from_first_axis"] < d4
            row["d4"] = cylinder[0] if cylinder is not None else None
            row["impossible"] = any((r["kept"] == 0 and r["solutions"] == max_solutions) or r.get("inner_cylinder", False)
                                    for r in row.values() if isinstance(r, dict))
            out[f"{g} > {h}"] = row
    return out


def _why(grasps: dict, max_solutions: int) -> str:
    """The proof that no grasp of an object can be made, in words."""
    inner = [(g, name, r) for g, row in grasps.items() for name, r in row.items()
             if isinstance(r, dict) and r.get("inner_cylinder")]
    if len(inner) and len({g for g, _, _ in inner}) == len(grasps):
        g, name, r = inner[0]
        return (f"no inverse kinematics solution of the {name}: its wrist point is {1000 * r['wrist_from_first_axis']:.2f} mm "
                f"from the first axis, which it never comes nearer than d4 = {1000 * grasps[g]['d4']:.2f} mm")
    return ("no grasp or pregrasp configuration within the joint limits and collision-free "
            f"(all {max_solutions} inverse kinematics solutions found)")


def main(argv: list[str] | None = None) -> int:
    p = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    p.add_argument("problem")
    p.add_argument("lines", type=Path)
    p.add_argument("-o", "--output", type=Path, required=True)
    p.add_argument("--max-solutions", type=int, default=8)
    p.add_argument("--starts", type=int, default=300)
    args = p.parse_args(argv)
    from manipulation.scene import build_scene
    from manipulation.spec import load_problem

    scene = build_scene(load_problem(args.problem))
    out = []
    for text in args.lines.read_text().splitlines():
        line = json.loads(text)
        failure = line.get("failure") or {}
        if failure.get("reason") == "planning_failed" and line.get("final_poses"):
            q = scene.q_init.copy()
            for obj, pose in line["final_poses"].items():
                i = scene.objects[obj].idx_q
                q[i:i + 7] = pose
            line["reach"] = {obj: reach(scene, q, obj, args.max_solutions, args.starts) for obj in line["final_poses"]}
            stuck = {obj: _why(grasps, args.max_solutions)
                     for obj, grasps in line["reach"].items() if grasps and all(r["impossible"] for r in grasps.values())}
            if stuck:
                line["unreachable_grasp"] = stuck
            print(json.dumps({"trial": line["trial"], "scenario": line.get("scenario"), "reach": line["reach"]}), flush=True)
        out.append(json.dumps(line) + "\n")
    from manipulation.io import write_atomic

    write_atomic(args.output, "".join(out))
    return 0


if __name__ == "__main__":
    sys.exit(main())

#!/usr/bin/env python
"""Camera and simulation speed on a bundled problem (default panda_box).

usage: python benchmarks/bench_vision.py [--problem panda_box] [--frames 200] [--seconds 4]
prints JSON lines:
  {"bench": "camera", camera, resolution, frames, seen_rate, render_ms_median, render_ms_p95,
   detect_ms_median, detect_ms_p95, pnp_ms_median, pnp_ms_p95}
      per frame at the camera's declared resolution, the object moved at random on its
      support between frames; detect = grayscale + ArUco detection with AprilTag corner
      refinement, pnp = IPPE_SQUARE pose of each marker found, detect_window = detection
      and pose with the marker expected 1.4 cm from where it is (searched in a window);
  {"bench": "simulation", mode, steps, steps_per_s, real_time_factor, timestep}
      one servo command per step as a controller would send it; mode "physics" without
      images, "camera_30hz" with the listed cameras (each alone, then all) rendered and
      searched at 30 Hz (in a window around the last detection once a marker is seen).
"""

from __future__ import annotations

import argparse
import json
import time
from pathlib import Path

import numpy as np
import pinocchio as pin

from manipulation.scene import build_scene
from manipulation.simulation import Simulator, build_mujoco_model
from manipulation.spec import load_problem
from manipulation.vision import Intrinsics, MarkerDetector

PROBLEMS = Path(__file__).resolve().parents[1] / "problems"
OFF = pin.SE3(np.eye(3), np.array([0.01, 0.01, 0.0]))  # the belief's error in the windowed detection


def stats(name: str, seconds: list[float]) -> dict[str, float]:
    ms = 1e3 * np.asarray(seconds)
    return {f"{name}_ms_median": round(float(np.median(ms)), 3), f"{name}_ms_p95": round(float(np.percentile(ms, 95)), 3)}


def true_marker_pose(scene, sim: Simulator, marker: str) -> pin.SE3:
    """The true world pose of a marker, from pinocchio on the simulated configuration."""
    data = scene.model.createData()
    pin.framesForwardKinematics(scene.model, data, sim.configuration())
    return data.oMf[scene.markers[marker].frame_id].copy()


def camera_bench(scene, sim: Simulator, camera: str, frames: int, rng: np.random.Generator) -> dict:
    mj = sim.mj
    detector = MarkerDetector(scene.markers.values(), Intrinsics.from_mujoco(mj.model, mj.camera_ids[camera]))
    home = {o: sim.object_pose(o) for o in scene.objects}
    render, detect, pnp, windowed, seen = [], [], [], [], 0
    sim.render(camera)  # the first call creates the GL context
    for _ in range(frames):
        for o, pose in home.items():
            jitter = pin.SE3(pin.utils.rotate("z", rng.uniform(-0.5, 0.5)), np.array([*rng.uniform(-0.03, 0.03, 2), 0.0]))
            sim.set_object_pose(o, pose * jitter)
        t0 = time.perf_counter()
        image = sim.render(camera)
        t1 = time.perf_counter()
        found = detector.corners(image)
        t2 = time.perf_counter()
        for name, pixels in found.items():
            detector.pose(name, pixels, sim.camera_pose(camera))
        t3 = time.perf_counter()
        render.append(t1 - t0)
        detect.append(t2 - t1)
        if found:
            pnp.append((t3 - t2) / len(found))
            seen += 1
            believed = {k: true_marker_pose(scene, sim, k) * OFF for k in found}
            t4 = time.perf_counter()
            detector.detect(image, sim.camera_pose(camera), expected=believed)
            windowed.append(time.perf_counter() - t4)
    for o, pose in home.items():
        sim.set_object_pose(o, pose)
    width, height = (int(x) for x in mj.model.cam_resolution[mj.camera_ids[camera]])
    out = {"bench": "camera", "problem": scene.problem.name, "camera": camera, "resolution": [width, height], "frames": frames,
           "seen_rate": seen / frames, **stats("render", render), **stats("detect", detect)}
    for name, values in (("pnp", pnp), ("detect_window", windowed)):
        out.update(stats(name, values) if pnp else {f"{name}_ms_median": None, f"{name}_ms_p95": None})
    return out


def simulation_bench(scene, sim: Simulator, seconds: float, cameras: list[str], camera_rate: float = 30.0) -> dict:
    mj = sim.mj
    detectors = {c: MarkerDetector(scene.markers.values(), Intrinsics.from_mujoco(mj.model, mj.camera_ids[c])) for c in cameras}
    sim.reset()
    q = sim.configuration()
    v = np.zeros(scene.nv)
    steps = round(seconds / sim.timestep)
    every = round(1.0 / (camera_rate * sim.timestep)) if cameras else 0
    last: dict[str, dict] = {c: {} for c in detectors}
    t0 = time.perf_counter()
    for k in range(steps):
        sim.command(q, v)
        sim.step()
        if every and k % every == 0:
            for c, detector in detectors.items():
                seen = detector.detect(sim.render(c), sim.camera_pose(c), expected=last[c])
                last[c] = {name: o.world_marker for name, o in seen.items()}
    wall = time.perf_counter() - t0
    return {"bench": "simulation", "problem": scene.problem.name, "mode": f"camera_{camera_rate:g}hz" if cameras else "physics",
            "cameras": cameras, "steps": steps, "steps_per_s": round(steps / wall),
            "real_time_factor": round(steps * sim.timestep / wall, 2), "timestep": sim.timestep}


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    parser.add_argument("--problem", default="panda_box")
    parser.add_argument("--frames", type=int, default=200)
    parser.add_argument("--seconds", type=float, default=4.0, help="simulated time of each simulation run")
    parser.add_argument("--seed", type=int, default=0)
    args = parser.parse_args()
    scene = build_scene(load_problem(PROBLEMS / f"{args.problem}.yaml"))
    rng = np.random.default_rng(args.seed)
    with Simulator(build_mujoco_model(scene)) as sim:
        for camera in scene.cameras:
            print(json.dumps(camera_bench(scene, sim, camera, args.frames, rng)), flush=True)
        print(json.dumps(simulation_bench(scene, sim, args.seconds, [])), flush=True)
        for cameras in ([[c] for c in scene.cameras] + [list(scene.cameras)]) if len(scene.cameras) > 1 else [list(scene.cameras)]:
            if cameras:
                print(json.dumps(simulation_bench(scene, sim, args.seconds, cameras)), flush=True)


if __name__ == "__main__":
    main()

"""Time along a plan and a run: segments laid end to end, the plan file's geodesic path,
a run's simulated samples with the plan beside them."""

from __future__ import annotations

from pathlib import Path

import numpy as np
import pinocchio as pin

from manipulation.planning.plan_file import read_plan
from manipulation.scene import build_scene
from manipulation.spec import load_problem
from manipulation.viewer.timeline import PlanTimeline, RunTimeline

from .conftest import UR3_BOX


def _timeline(ur3_plan: Path) -> tuple[pin.Model, PlanTimeline]:
    scene = build_scene(load_problem(UR3_BOX))
    return scene.model, PlanTimeline.of(scene.model, read_plan(ur3_plan))


def test_segments_play_end_to_end_through_their_waypoints(ur3_plan: Path) -> None:
    model, tl = _timeline(ur3_plan)
    durations = [float(s.times[-1]) for s in tl.segments]
    assert np.isclose(tl.duration, sum(durations))
    for k, seg in enumerate(tl.segments):
        if durations[k] == 0:
            continue
        inside = tl.starts[k] + 0.5 * durations[k]
        assert tl.segment_at(inside) == k
        for t_local, q in zip(seg.times, seg.waypoints):
            if 0 < t_local < durations[k]:
                assert np.allclose(tl.configuration_at(tl.starts[k] + t_local), q, atol=1e-9)
    assert np.allclose(tl.configuration_at(-1.0), tl.segments[0].waypoints[0])
    assert np.allclose(tl.configuration_at(tl.duration + 1.0), tl.segments[-1].waypoints[-1])
    assert tl.frame_at(0.3)[1] is None


def test_between_waypoints_the_path_is_the_geodesic(ur3_plan: Path) -> None:
    model, tl = _timeline(ur3_plan)
    seg = next(s for s in tl.segments if len(s.times) > 2)
    k = tl.segments.index(seg)
    t0, t1 = seg.times[0], seg.times[1]
    q = tl.configuration_at(tl.starts[k] + 0.25 * t0 + 0.75 * t1)
    assert np.allclose(q, pin.interpolate(model, seg.waypoints[0], seg.waypoints[1], 0.75))
    assert np.isclose(np.linalg.norm(q[-4:]), 1.0)  # the box's quaternion stays unit along the path


def test_a_run_shows_the_simulated_samples_and_the_plan_as_its_ghost(ur3_plan: Path) -> None:
    model, tl = _timeline(ur3_plan)
    n = len(tl.segments)
    lag = 0.2  # each segment began 0.2 s later in the run than in the plan
    planned_starts = tl.starts + lag * (1 + np.arange(n))
    sample_t = np.linspace(0.0, tl.duration + lag * n, 50)
    sample_q = np.array([tl.configuration_at(t) for t in np.linspace(0.0, tl.duration, 50)])
    run = RunTimeline(model, tl, planned_starts, planned_starts - 0.05, sample_t, sample_q, float(sample_t[-1]))
    t = planned_starts[1] + 0.1
    simulated, ghost = run.frame_at(t)
    assert run.segment_at(t) == 1
    assert np.allclose(ghost, tl.configuration_at(tl.starts[1] + 0.1))
    i = np.searchsorted(sample_t, t)
    assert np.allclose(simulated, pin.interpolate(model, sample_q[i - 1], sample_q[i],
                                                  (t - sample_t[i - 1]) / (sample_t[i] - sample_t[i - 1])))
    unknown = RunTimeline(model, tl, planned_starts, planned_starts, np.zeros(0), np.zeros((0, 0)), 3.0)
    q, ghost = unknown.frame_at(t)
    assert ghost is None and np.allclose(q, tl.configuration_at(tl.starts[1] + 0.1))

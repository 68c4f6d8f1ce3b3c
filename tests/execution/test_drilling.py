"""Drilling ur10_plate in MuJoCo: the fixture holds the plate where it was put, the
cameras localize it to well under a millimetre at every hole, and the holes are hit within
1 mm / 1 deg with vision on and missed open loop when the plate is not where the model
says."""

from __future__ import annotations

import numpy as np
import pinocchio as pin
import pytest

from manipulation.execution import Perturbation, failure_error
from manipulation.execution.bench import _hole_summary
from manipulation.execution.localization import fixed_parts_with_markers, localize
from manipulation.execution.plot import plot_trace
from manipulation.execution.executor import Trace
from manipulation.execution.report import HoleResult, hole_error

from .conftest import drilled_with_and_without_vision, scene_of

PLATE = "ur10_plate"
MOVED = Perturbation("plate", 0.03, -0.02, np.radians(6.0))


@pytest.fixture(scope="module")
def sim():
    from manipulation.simulation import Simulator, build_mujoco_model

    with Simulator(build_mujoco_model(scene_of(PLATE))) as s:
        yield s


def _moved(sim) -> pin.SE3:
    sim.reset()
    sim.set_object_pose("plate", MOVED.apply(sim.object_pose("plate")))
    return sim.object_pose("plate")


def test_the_fixture_holds_the_plate_where_it_was_put(sim) -> None:
    put = _moved(sim)
    sim.step(500)  # 1 s under gravity
    dp = np.linalg.norm(sim.object_pose("plate").translation - put.translation)
    assert dp < 3e-4  # the weld is a stiff spring: the 5 kg plate sags a tenth of a millimetre


def test_localization_is_within_half_a_millimetre_at_every_hole(sim) -> None:
    scene = scene_of(PLATE)
    assert fixed_parts_with_markers(scene) == ("plate",)
    truth = _moved(sim)
    loc = localize(scene, sim, scene.q_init, "plate")
    assert loc is not None and loc.markers >= 3 and loc.fits >= 2
    for h in scene.handles.values():
        on_plate = scene.model.frames[h.frame_id].placement
        assert np.linalg.norm((loc.pose * on_plate).translation - (truth * on_plate).translation) < 5e-4, h.name


def test_markers_no_camera_sees_give_no_localization(problem_variant) -> None:
    from manipulation.scene import build_scene
    from manipulation.simulation import Simulator, build_mujoco_model
    from manipulation.spec import load_problem

    # every marker on the back face, turned away from both cameras (z = +x of the plate)
    path = problem_variant(PLATE, ("xyz: [-0.0101,", "xyz: [0.0101,"),
                           ("quat: [0.5, -0.5, -0.5, 0.5]", "quat: [0.5, 0.5, 0.5, 0.5]"))
    scene = build_scene(load_problem(path))
    with Simulator(build_mujoco_model(scene)) as s:
        s.reset()
        assert localize(scene, s, scene.q_init, "plate") is None


def test_hole_error_is_the_tip_distance_and_the_axis_angle() -> None:
    hole = pin.SE3(np.eye(3), np.array([1.0, 0.0, 0.0]))
    tool = pin.SE3(pin.utils.rpyToMatrix(0.3, 0.01, 0.0), np.array([1.0, 0.0005, 0.0]))  # turned about x: free
    e = hole_error(tool, hole)
    assert e.position_error == pytest.approx(0.0005) and e.axis_error == pytest.approx(0.01, rel=1e-3)
    assert e.within_tolerance and not hole_error(tool, pin.SE3(np.eye(3), np.array([1.0, 0.002, 0.0]))).within_tolerance


def test_hole_summary_counts_a_hole_never_reached_as_missed() -> None:
    ok = {"position_error": 2e-4, "axis_error": 1e-3, "within_tolerance": True}
    bad = {"position_error": 3e-2, "axis_error": 1e-1, "within_tolerance": False}
    rows = [{"success": True, "holes_planned": 2, "holes": {"a": ok, "b": ok}},
            {"success": False, "holes_planned": 2, "holes": {"a": bad}}]
    s = _hole_summary(rows)
    assert s["holes_within_rate"] == 0.5 and s["runs_all_holes_within_rate"] == 0.5
    assert s["hole_position_error_max"] == pytest.approx(3e-2)


def test_plot_has_a_panel_of_the_holes(tmp_path) -> None:
    trace = Trace(t=[0.0, 1.0], segment=[0, 0], transition_position=[1e-3, 1e-4], transition_orientation=[1e-3, 1e-4],
                  posture=[1e-3, 1e-4], boundaries=[0.0])
    out = tmp_path / "holes.png"
    plot_trace(trace, out, "t", holes={"plate/hole_1": HoleResult(2e-4, 1e-3), "plate/hole_2": HoleResult(1.5e-3, 2e-2)})
    assert out.read_bytes()[:8] == b"\x89PNG\r\n\x1a\n"


@pytest.mark.slow
def test_every_hole_within_1mm_with_vision_and_missed_open_loop() -> None:
    _, blind = drilled_with_and_without_vision(PLATE, MOVED, 8)
    msg = str(failure_error(blind))
    assert blind.failure is None and "'plate/hole_1' was reached" in msg and "1 mm and 1 deg" in msg

"""A standing robot in MuJoCo: talos_box executes on its own feet (slow), it stands still
under its servos, and the monitor names a fall, a CoM out of the polygon and a slipping foot."""

from __future__ import annotations

import numpy as np
import pinocchio as pin
import pytest

from manipulation.execution import ExecutionOptions, classify, execute
from manipulation.execution.report import ANGLE_TOLERANCE, POSITION_TOLERANCE
from manipulation.execution.standing import StanceMonitor
from manipulation.simulation import Simulator, build_mujoco_model
from manipulation.errors import PlanningFailed
from tests.bundled import planned
from tests.execution.conftest import graph_of, scene_of


@pytest.fixture(scope="module")
def talos():
    return scene_of("talos_box")


def test_talos_stands_on_its_feet_under_its_servos(talos):
    with Simulator(build_mujoco_model(talos)) as sim:
        monitor = StanceMonitor.of(talos)
        q0 = sim.configuration()
        monitor.start(q0)
        monitor.begin()
        for _ in range(10):
            sim.command(q0)
            sim.step(100)
            assert monitor.update(sim.configuration()) is None
        figures = monitor.summary()["talos"]
        # nothing holds it but its feet: it settles onto the floor 1 mm below its soles and stays
        assert figures["base_drop"] < 0.005 and figures["foot_slip_mm"] < 1.0 and figures["com_margin"] > 0.05


def _moved(scene, q: np.ndarray, dz: float = 0.0, dx: float = 0.0) -> np.ndarray:
    out = q.copy()
    i = scene.roots["talos"].idx_q
    out[i + 2] += dz
    out[i] += dx
    return out


def test_the_monitor_names_a_fall_and_a_slipping_foot(talos):
    monitor = StanceMonitor.of(talos)
    q0 = talos.q_init
    monitor.start(q0)
    monitor.begin()
    assert monitor.update(q0) is None
    fell = monitor.update(_moved(talos, q0, dz=-0.2))
    assert fell is not None and fell.reason == "fall" and "sank 20 cm" in fell.message and fell.task == "com:talos"
    monitor.begin()
    slid = monitor.update(_moved(talos, q0, dx=0.01))  # the whole robot 1 cm along: both feet slid
    assert slid is not None and slid.reason == "foot_slip" and slid.task == "foot:talos/left_sole_link"


def test_the_monitor_measures_the_com_margin_and_names_a_com_outside(talos):
    monitor = StanceMonitor.of(talos)
    q0 = talos.q_init
    monitor.start(q0)
    monitor.begin()
    monitor.update(q0)
    b = talos.balance["talos"]
    margin = monitor.summary()["talos"]["com_margin"]
    assert margin == pytest.approx(float(np.min(b.offsets + b.margin - b.normals @ _com_in_foot(talos, q0))))
    # the body pitched forward about the ankles (the root turned, the feet kept flat is not
    # needed here: the monitor reads the CoM in the first foot's frame)
    q = q0.copy()
    leg = [talos.model.getJointId(f"talos/leg_{s}_5_joint") for s in ("left", "right")]
    for j in leg:
        q[talos.model.joints[j].idx_q] -= 0.4
    lost = monitor.update(q)
    assert lost is not None and lost.reason == "balance" and "left the support polygon" in lost.message


def _com_in_foot(scene, q):
    from manipulation.constraints.com import subtree_com

    data = scene.model.createData()
    pin.framesForwardKinematics(scene.model, data, q)
    b = scene.balance["talos"]
    return data.oMf[b.foot_frames[0]].actInv(subtree_com(scene.model, scene.model.createData(), q, b.root_joint))[:2]


def _a_talos_plan():
    """A plan of talos_box: the sequence planner solves it 3 times in 5 (docs/robots.md),
    and its time budgets make a seed's outcome depend on the machine's load, so the first
    of a few seeds that plans (execution, not planning, is what is tested here)."""
    for seed in (0, 1, 2, 3):
        try:
            return planned("talos_box", "sequence", seed, 150.0)
        except PlanningFailed:
            continue
    pytest.fail("talos_box did not plan with seeds 0 to 3")


@pytest.mark.slow
def test_talos_box_moves_the_box_keeping_its_balance(talos):
    """The cube moved 2.5 cm and 0.2 rad off its model: with the head camera, it is grasped
    where it is and put within 5 mm / 3 deg of the goal, the CoM 1 cm inside the soles'
    polygon, the soles within 1 mm of where they stood; open loop, the grasp misses."""
    from manipulation.execution.perturbation import Perturbation

    plan = _a_talos_plan()
    roles = classify(graph_of("talos_box"), talos, plan)
    moved = (Perturbation("box", 0.025, -0.02, 0.2),)
    report, _ = execute(talos, plan, roles, ExecutionOptions(vision=True, perturbations=moved))
    assert report.failure is None, report.failure
    box = report.objects["box"]
    assert box.position_error < POSITION_TOLERANCE and box.angle_error < ANGLE_TOLERANCE and report.success
    for seg in report.segments:
        figures = seg.roots["talos"]
        assert figures["com_margin"] > 0.01 and figures["foot_slip_mm"] < 1.0 and figures["foot_tilt_deg"] < 1.0
    blind, _ = execute(talos, plan, roles, ExecutionOptions(vision=False, perturbations=moved))
    assert not blind.success and blind.failure.reason == "grasp_missed"


def test_the_head_camera_finds_the_box_marker_on_both_tables(talos):
    """talos_box's head camera (on the RGB-D optical frame, the head bowed and turned to
    the right) sees the cube's marker on either table, within 2 mm of where it is."""
    from manipulation.vision.camera import Intrinsics
    from manipulation.vision.detection import MarkerDetector

    mj = build_mujoco_model(talos)
    with Simulator(mj) as sim:
        sim.step(50)  # standing on its own feet
        detector = MarkerDetector(talos.markers.values(), Intrinsics.from_mujoco(sim.model, mj.camera_ids["head"]))
        marker = talos.model.frames[talos.markers["box/top"].frame_id].placement
        for xyz in ([0.48, -0.33, 0.805], [0.42, 0.13, 0.805]):  # beyond the 3 cm of a perturbation, table a then b
            sim.set_object_pose("box", pin.SE3(pin.rpy.rpyToMatrix(0, 0, 0.26), np.array(xyz)))
            sim.step(5)
            seen = detector.detect(sim.render("head"), sim.camera_pose("head"))
            assert set(seen) == {"box/top"}
            assert np.linalg.norm(seen["box/top"].world_marker.translation - (sim.object_pose("box") * marker).translation) < 0.002


def test_a_free_flyer_that_does_not_stand_is_refused(tmp_path):
    import yaml

    from manipulation.scene import build_scene
    from manipulation.simulation.mjcf import FloatingRootNotSimulated
    from manipulation.spec import load_problem
    from tests.execution.conftest import PROBLEMS

    data = yaml.safe_load((PROBLEMS / "talos_box.yaml").read_text())
    del data["robots"]["talos"]["balance"]
    path = tmp_path / "talos_floating.yaml"
    path.write_text(yaml.safe_dump(data))
    with pytest.raises(FloatingRootNotSimulated, match="free-flyer root but no 'balance'"):
        build_mujoco_model(build_scene(load_problem(path)))


@pytest.mark.slow
def test_romeo_turns_the_placard_over_with_both_hands_on_its_own_feet():
    """romeo_placard (sequence, seed 0): the right hand takes the placard from the left,
    the left takes it back by its other handle, and the placard is turned by pi. Every
    weld takes and holds (no failure, nothing dropped), Romeo keeps its CoM 1 cm inside
    its soles and its feet within 1 mm, and the placard ends within 5 mm / 3 deg of its
    goal: the feet are held where they stand (not 2 mm above, where the plan's init has
    them), and the last transfer servos the placard's pose in the world, which the left
    hand carries to where the plan leaves it held (docs/execution.md)."""
    romeo = scene_of("romeo_placard")
    plan = planned("romeo_placard", "sequence", 0, 120.0)
    roles = classify(graph_of("romeo_placard"), romeo, plan)
    assert [r.kind for r in roles].count("handover") == 2
    assert roles[-1].kind == "transfer" and roles[-1].to_goal and roles[-1].gripper == "romeo/l_hand"
    report, _ = execute(romeo, plan, roles, ExecutionOptions(vision=False))
    assert report.failure is None, report.failure
    placard = report.objects["placard"]
    assert not placard.dropped
    assert placard.position_error < POSITION_TOLERANCE and placard.angle_error < ANGLE_TOLERANCE and report.success
    for seg in report.segments:
        figures = seg.roots["romeo"]
        assert figures["com_margin"] > 0.01 and figures["foot_slip_mm"] < 1.0 and figures["foot_tilt_deg"] < 1.0

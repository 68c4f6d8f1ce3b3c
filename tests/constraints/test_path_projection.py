"""Progressive projection of straight paths on leaves."""

from __future__ import annotations

import numpy as np
import pinocchio as pin
import pytest

from manipulation.constraints import (
    ConstraintSet,
    ExplicitPlacement,
    Implicit,
    Placement,
    PlacementComplement,
    ProgressiveProjector,
    Transformation,
    explicit_grasp,
    grasp,
)


def assert_valid_prefix(cs, projector, path):
    model = cs.model
    for q in path.waypoints:
        assert cs.is_satisfied(q)
    for a, b in zip(path.waypoints[:-1], path.waypoints[1:]):
        assert pin.distance(model, a, b) <= projector.jump_factor * projector.step + 1e-9


def transit_leaf(scene, rng):
    model = scene.model
    pl = Placement(model, [scene.box_bottom], [scene.table])
    state = ConstraintSet(model, [Implicit.equal_to_zero(pl)])
    leaf = ConstraintSet(
        model, [Implicit.equal_to_zero(pl), Implicit.equality(PlacementComplement(pl))]
    )
    q0 = state.project(scene.random_q(rng)).q
    return leaf.with_rhs_from(q0), q0


def test_transit_path_keeps_the_box_and_never_jumps(scene, rng):
    leaf, q0 = transit_leaf(scene, rng)
    q1 = q0.copy()
    q1[:6] = rng.uniform(-2.0, 2.0, 6)  # the arm moves, the box does not
    projector = ProgressiveProjector(leaf, step=0.1)
    path = projector.project(q0, q1)
    assert path.success and path.fraction == 1.0 and path.reason == "complete"
    assert_valid_prefix(leaf, projector, path)
    assert len(path.waypoints) >= pin.distance(scene.model, q0, q1) / 0.1
    np.testing.assert_allclose(path.end, q1, atol=1e-6)
    for q in path.waypoints:
        np.testing.assert_allclose(q[6:13], q0[6:13], atol=1e-6)


def test_transfer_path_object_follows_gripper(scene, rng):
    model = scene.model
    leaf = ConstraintSet(model, [], [explicit_grasp(model, scene.gripper, scene.handle)])
    q0 = leaf.project(scene.random_q(rng)).q
    q1 = leaf.project(scene.random_q(rng)).q
    projector = ProgressiveProjector(leaf, step=0.05)
    path = projector.project(q0, q1)
    assert path.success
    assert_valid_prefix(leaf, projector, path)
    np.testing.assert_allclose(path.end, q1, atol=1e-9)
    g = grasp(model, scene.gripper, scene.handle)
    assert max(np.abs(g.value(q)).max() for q in path.waypoints) < 1e-9


def implicit_grasp_moves(scene, rng, count: int = 8):
    """``(leaf, start, end)``: the implicit grasp leaf and pairs of its points, the end one
    a planner's extension would pick (a third of the way to a random sample)."""
    model = scene.model
    cs = ConstraintSet(model, [Implicit.equal_to_zero(grasp(model, scene.gripper, scene.handle))])
    for _ in range(count):
        r0 = cs.project(scene.random_q(rng))
        r1 = cs.project(pin.interpolate(model, r0.q, scene.random_q(rng), 0.3))
        if r0.success and r1.success:
            yield cs, r0.q, r1.q


@pytest.mark.parametrize("step", [0.05, 0.2])
def test_implicit_grasp_path_is_projected_sample_by_sample(scene, rng, step):
    """Each sample on the leaf, within the jump bound of the one before; the last one is
    the projected end itself (at a step of 0.2, Newton from the previous sample lands on
    the curved leaf a few millimetres from it)."""
    model = scene.model
    done = tried = 0
    for cs, q0, q1 in implicit_grasp_moves(scene, rng):
        tried += 1
        projector = ProgressiveProjector(cs, step=step)
        path = projector.project(q0, q1)
        assert_valid_prefix(cs, projector, path)
        # the interpolated straight path itself leaves the manifold between the ends
        assert not cs.is_satisfied(pin.interpolate(model, q0, q1, 0.5))
        if path.success:
            done += 1
            assert pin.distance(model, path.end, q1) <= projector.end_tolerance
            np.testing.assert_array_equal(path.end, cs.project(q1, wrap_angles=False).q)
    assert tried >= 5 and done >= 0.6 * tried


def test_a_rejected_sample_ends_the_projection_before_it(scene, rng):
    """``accept`` failing at the k-th sample: the samples before it, as the projection
    without ``accept`` has them, and no sample projected beyond it."""
    checked = 0
    for cs, q0, q1 in implicit_grasp_moves(scene, rng):
        projector = ProgressiveProjector(cs, step=0.05)
        whole = projector.project(q0, q1)
        if len(whole.waypoints) < 4:
            continue
        seen = []
        path = projector.project(q0, q1, accept=lambda q: seen.append(q) is None and len(seen) < 3)
        assert not path.success and path.reason == "rejected" and len(seen) == 3
        np.testing.assert_array_equal(path.waypoints, whole.waypoints[:3])
        checked += 1
    assert checked >= 3


def test_a_move_stopped_before_its_progress_is_measured_never_projects_its_end(scene, rng, monkeypatch):
    """The end's projection is made when the progress window first needs it: a move whose
    first sample is rejected costs that sample's projection only."""
    solves = []
    project = ConstraintSet.project
    monkeypatch.setattr(ConstraintSet, "project", lambda self, q, *a, **k: solves.append(1) or project(self, q, *a, **k))
    checked = 0
    for cs, q0, q1 in implicit_grasp_moves(scene, rng):
        projector = ProgressiveProjector(cs, step=0.05)
        if pin.distance(scene.model, q0, q1) < 2 * projector.progress_window * projector.step:
            continue
        solves.clear()
        path = projector.project(q0, q1, accept=lambda q: False)
        assert path.reason == "rejected" and len(path.waypoints) == 1 and len(solves) == 1
        checked += 1
    assert checked >= 3


def test_path_to_an_unreachable_end_returns_the_valid_prefix(scene, rng):
    """Gripper held at a point 0.3 m from the base: a straight path towards arm
    configurations that stretch the arm elsewhere ends early, cleanly."""
    model = scene.model
    target = pin.SE3(np.eye(3), np.array([0.3, 0.0, 0.15]))
    f = Transformation(model, scene.gripper, None, target, (True, True, True, False, False, False))
    cs = ConstraintSet(model, [Implicit.equal_to_zero(f)])
    projector = ProgressiveProjector(cs, step=0.05)
    reasons = set()
    for _ in range(10):
        r0 = cs.project(scene.random_q(rng))
        if not r0.success:
            continue
        q1 = scene.random_q(rng)
        path = projector.project(r0.q, q1)
        assert_valid_prefix(cs, projector, path)
        assert 0.0 <= path.fraction <= 1.0
        assert not path.success or path.fraction == 1.0
        reasons.add(path.reason)
    assert reasons - {"complete"}, reasons


def test_start_off_the_leaf_is_reported(scene, rng):
    leaf, q0 = transit_leaf(scene, rng)
    q_off = q0.copy()
    q_off[8] += 0.2  # box lifted
    path = ProgressiveProjector(leaf).project(q_off, q0)
    assert not path.success and path.fraction == 0.0 and path.reason == "start not on the leaf"


def test_explicit_transit_leaf(scene, rng):
    model = scene.model
    ep = ExplicitPlacement(model, [scene.box_bottom], [scene.table])
    state = ConstraintSet(model, [], [ep], rhs_from_input=[ep.name])
    q0 = state.project(scene.random_q(rng)).q
    leaf = ConstraintSet(model, [], [ep]).with_rhs_from(q0)
    q1 = leaf.project(scene.random_q(rng)).q
    projector = ProgressiveProjector(leaf, step=0.1)
    path = projector.project(q0, q1)
    assert path.success
    assert_valid_prefix(leaf, projector, path)


def test_rigid_leaf_between_two_postures_fails(scene, rng):
    """Grasped and placed (intersec leaf): the 6-dof arm is locked up to its discrete
    inverse-kinematics branches, so a path between two different postures cannot stay on
    the leaf; the projector must not call it complete."""
    model = scene.model
    g = explicit_grasp(model, scene.gripper, scene.handle)
    on_table = Implicit.equal_to_zero(Placement(model, [scene.box_bottom], [scene.table]))
    state = ConstraintSet(model, [on_table], [g])
    rigid = ConstraintSet(model, [], [g, ExplicitPlacement(model, [scene.box_bottom], [scene.table])])
    tried = 0
    for _ in range(20):
        r0 = state.project(scene.random_q(rng))
        if not r0.success:
            continue
        leaf = rigid.with_rhs_from(r0.q)
        r1 = leaf.project(scene.random_q(rng))
        if not r1.success or pin.distance(model, r0.q, r1.q) < 0.5:
            continue
        tried += 1
        projector = ProgressiveProjector(leaf, step=0.05)
        path = projector.project(r0.q, r1.q)
        assert not path.success and path.reason in ("no progress", "jump", "projection failed")
        assert_valid_prefix(leaf, projector, path)
        if tried == 3:
            break
    assert tried >= 1

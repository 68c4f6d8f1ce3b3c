"""Projection on states and leaves: satisfaction, right-hand sides, explicit vs implicit,
bounds, priorities, infeasible cases."""

from __future__ import annotations

import numpy as np
import pinocchio as pin
import pytest

from manipulation.constraints import (
    Comparison,
    ConstraintSet,
    ExplicitLockedJoint,
    ExplicitPlacement,
    ExplicitRelativePose,
    Implicit,
    LockedJoint,
    Placement,
    PlacementComplement,
    SolverSettings,
    Transformation,
    explicit_grasp,
    grasp,
    pregrasp,
    preplacement,
)

from .conftest import finite_difference_jacobian


def placement(scene):
    return Placement(scene.model, [scene.box_bottom], [scene.table, scene.shelf])


def grasp_fn(scene, mask=(True,) * 6):
    return grasp(scene.model, scene.gripper, scene.handle, mask=mask)


def frame_pose(scene, q, frame):
    data = scene.model.createData()
    pin.framesForwardKinematics(scene.model, data, q)
    return data.oMf[frame].copy()


def test_projection_satisfies_constraints_to_threshold(scene, rng):
    sets = [
        ConstraintSet(scene.model, [Implicit.equal_to_zero(grasp_fn(scene))]),
        ConstraintSet(scene.model, [Implicit.equal_to_zero(placement(scene))]),
        ConstraintSet(scene.model, [], [explicit_grasp(scene.model, scene.gripper, scene.handle)]),
        ConstraintSet(
            scene.model,
            [Implicit.equal_to_zero(placement(scene))],
            [explicit_grasp(scene.model, scene.gripper, scene.handle)],
        ),
    ]
    for cs in sets:
        successes = 0
        for _ in range(15):
            res = cs.project(scene.random_q(rng))
            if res.success:
                successes += 1
                assert res.residual <= cs.settings.error_threshold
                assert cs.residual(res.q) <= cs.settings.error_threshold
                assert cs.is_satisfied(res.q)
                np.testing.assert_allclose(np.linalg.norm(res.q[9:13]), 1.0, atol=1e-12)
        assert successes >= 6, cs


def test_placement_projection_rests_box_on_a_polygon(scene, rng):
    cs = ConstraintSet(scene.model, [Implicit.equal_to_zero(placement(scene))])
    for _ in range(10):
        res = cs.project(scene.random_q(rng))
        assert res.success
        M = frame_pose(scene, res.q, scene.model.getFrameId("box/base_link"))
        bottom = M.act(np.array([0.0, 0.0, -0.02]))
        up = M.rotation[:, 2]
        tol = 1e-4  # the centre may end on an edge, within the error threshold
        on_table = (abs(bottom[2] - 1e-4) < tol and 0.1 - tol <= bottom[0] <= 0.45 + tol
                    and abs(bottom[1]) <= 0.3 + tol)
        on_shelf = (abs(bottom[2] - 0.2 - 1e-4) < tol and -0.4 - tol <= bottom[0] <= -0.2 + tol
                    and abs(bottom[1]) <= 0.1 + tol)
        assert on_table or on_shelf, bottom
        assert up[2] > 1 - 1e-6


def test_pregrasp_projection_puts_gripper_above_handle(scene, rng):
    cs = ConstraintSet(
        scene.model,
        [Implicit.equal_to_zero(pregrasp(scene.model, scene.gripper, scene.handle, scene.clearance))],
    )
    done = 0
    for _ in range(10):
        res = cs.project(scene.random_q(rng))
        if not res.success:
            continue
        done += 1
        g, h = frame_pose(scene, res.q, scene.gripper), frame_pose(scene, res.q, scene.handle)
        # handle x points down (box -z): the gripper is clearance above along -x_handle
        np.testing.assert_allclose(g.translation, h.act(np.array([-scene.clearance, 0, 0])), atol=1e-4)
    assert done >= 5


def test_leaf_rhs_is_the_one_of_its_configuration(scene, rng):
    # one target polygon: an implicit placement picks the nearest pair at every
    # evaluation, so a leaf over several targets is ExplicitPlacement's job (its rhs
    # holds the pair, see test_explicit_leaf_rhs_and_rhs_from_input)
    pl = Placement(scene.model, [scene.box_bottom], [scene.table])
    comp = PlacementComplement(pl)
    base = ConstraintSet(
        scene.model, [Implicit.equal_to_zero(pl), Implicit.equality(comp)], name="transit"
    )
    state = ConstraintSet(scene.model, [Implicit.equal_to_zero(pl)])
    q0 = state.project(scene.random_q(rng)).q
    leaf = base.with_rhs_from(q0)
    np.testing.assert_allclose(leaf.rhs(comp.name), comp.value(q0), atol=1e-12)
    np.testing.assert_allclose(base.rhs(comp.name), 0.0)  # the copy left the original alone
    assert leaf.is_satisfied(q0)
    # a random configuration projected on that leaf puts the box back where q0 has it
    res = leaf.project(scene.random_q(rng))
    assert res.success
    np.testing.assert_allclose(res.q[6:9], q0[6:9], atol=1e-4)
    assert abs(abs(res.q[9:13] @ q0[9:13]) - 1) < 1e-8
    # another leaf through another placement differs
    q1 = state.project(scene.random_q(rng)).q
    assert not leaf.is_satisfied(q1)
    assert leaf.with_rhs_from(q1).is_satisfied(q1)


def test_explicit_leaf_rhs_and_rhs_from_input(scene, rng):
    ep = ExplicitPlacement(scene.model, [scene.box_bottom], [scene.table, scene.shelf])
    leaf_set = ConstraintSet(scene.model, [], [ep])
    state_set = ConstraintSet(scene.model, [], [ep], rhs_from_input=[ep.name])
    implicit_state = ConstraintSet(scene.model, [Implicit.equal_to_zero(placement(scene))])
    q = scene.random_q(rng)
    res = state_set.project(q)
    assert res.success and res.iterations == 0  # substitution only
    assert implicit_state.is_satisfied(res.q)
    np.testing.assert_allclose(res.q[:6], np.clip(q[:6], -np.pi, np.pi))  # arm untouched
    leaf = leaf_set.with_rhs_from(res.q)
    # the leaf through the projected configuration is the one the state projection chose
    np.testing.assert_allclose(leaf.rhs(ep.name), state_set.rhs(ep.name), atol=1e-12)
    pair, x, y, _ = leaf.rhs(ep.name)
    env = ep.pairs.pairs[int(pair)][2]
    assert (env.polygon_2d.normals @ [x, y] - env.polygon_2d.offsets).max() <= 1e-12
    r2 = leaf.project(scene.random_q(rng))
    np.testing.assert_allclose(r2.q[6:13], res.q[6:13], atol=1e-12)


def test_explicit_grasp_equals_implicit_grasp(scene, rng):
    """Same manifold: the explicit result satisfies the implicit grasp, and with the arm
    locked, the implicit solver finds the object pose substitution gives."""
    model = scene.model
    eg = explicit_grasp(model, scene.gripper, scene.handle)
    ig = Implicit.equal_to_zero(grasp_fn(scene))
    explicit_set = ConstraintSet(model, [], [eg])
    implicit_set = ConstraintSet(model, [ig])
    for _ in range(5):
        q = scene.random_q(rng)
        qe = explicit_set.project(q).q
        assert implicit_set.is_satisfied(qe)
        assert np.linalg.norm(grasp_fn(scene).value(qe)) < 1e-10
        arm_locked = [ExplicitLockedJoint(model, j, q[k : k + 1], name=f"lock{k}")
                      for k, j in enumerate(["shoulder_pan_joint", "shoulder_lift_joint",
                                             "elbow_joint", "wrist_1_joint", "wrist_2_joint",
                                             "wrist_3_joint"])]
        res = ConstraintSet(model, [ig], arm_locked).project(q)
        assert res.success
        np.testing.assert_allclose(res.q[:6], q[:6])
        np.testing.assert_allclose(res.q[6:9], qe[6:9], atol=1e-4)
        assert abs(abs(res.q[9:13] @ qe[9:13]) - 1) < 1e-8


def test_conflicting_explicit_becomes_implicit(scene, rng):
    """Grasp and placement both give the box pose: the second one is solved implicitly."""
    model = scene.model
    eg = explicit_grasp(model, scene.gripper, scene.handle)
    ep = ExplicitPlacement(model, [scene.box_bottom], [scene.table])
    cs = ConstraintSet(model, [], [eg, ep])
    assert cs.explicit == (eg,) and cs.converted == (ep,)
    q0 = ConstraintSet(model, [], [ep], rhs_from_input=[ep.name]).project(scene.random_q(rng)).q
    cs.set_rhs_from(q0)
    done = 0
    for _ in range(10):
        res = cs.project(scene.random_q(rng))
        if res.success:
            done += 1
            assert np.linalg.norm(grasp_fn(scene).value(res.q)) < 1e-10
            assert ConstraintSet(model, [], [ep]).with_rhs_from(q0).is_satisfied(res.q)
    assert done >= 3


def test_explicit_chain_jacobian_matches_finite_differences(scene, rng):
    """d(error)/d(free) through the substituted object pose."""
    model = scene.model
    cs = ConstraintSet(
        model,
        [Implicit.equal_to_zero(placement(scene))],
        [explicit_grasp(model, scene.gripper, scene.handle)],
    )
    free = cs.free_columns
    assert list(free) == list(range(6))
    for _ in range(3):
        q = cs.apply_explicit(scene.random_q(rng))
        (e, J), = cs.levels(q, jacobian=True)

        def error(qq):
            return cs.levels(cs.apply_explicit(qq), jacobian=False)[0][0]

        Jfd = finite_difference_jacobian(model, error, q)[:, free]
        np.testing.assert_allclose(J, Jfd, atol=1e-5)


def test_bounds_are_respected(scene, rng):
    model = scene.model.copy()
    model.lowerPositionLimit[:6] = -1.0
    model.upperPositionLimit[:6] = 1.0
    target = pin.SE3(pin.utils.rotate("y", np.pi / 2), np.array([0.3, 0.2, 0.2]))
    f = Transformation(model, model.getFrameId("ur3/gripper"), None, target)
    cs = ConstraintSet(model, [Implicit.equal_to_zero(f)])
    for _ in range(10):
        res = cs.project(scene.random_q(rng) * np.r_[np.full(6, 1 / np.pi), np.ones(7)])
        assert np.all(res.q[:6] >= -1.0) and np.all(res.q[:6] <= 1.0)
        assert np.all(np.abs(res.q[6:9]) <= 1.0)


def test_infeasible_fails_cleanly(scene, rng):
    far = pin.SE3(np.eye(3), np.array([3.0, 0.0, 0.0]))  # beyond the UR3's 0.5 m reach
    cs = ConstraintSet(
        scene.model,
        [Implicit.equal_to_zero(Transformation(scene.model, scene.gripper, None, far))],
        settings=SolverSettings(max_iterations=30),
    )
    q = scene.random_q(rng)
    res = cs.project(q)
    assert not res.success
    assert res.status in ("stalled", "max_iterations")
    assert res.residual > 2.0
    assert res.residual == pytest.approx(cs.residual(res.q), rel=1e-9)
    assert not cs.is_satisfied(res.q)


def test_lower_priority_in_null_space_of_higher(scene, rng):
    """Level 0: gripper position; level 1: an unreachable gripper orientation + position.
    From a start on level 0 (from a random one, a joint bound may stop level 0 too), level
    0 stays met exactly while level 1 is met only as well as it can be."""
    model = scene.model
    p = np.array([0.25, 0.1, 0.2])
    pos = Transformation(model, scene.gripper, None, pin.SE3(np.eye(3), p), (True,) * 3 + (False,) * 3, "position")
    wrong = Transformation(model, scene.gripper, None, pin.SE3(np.eye(3), p + [0.1, 0, 0]), name="pose")
    cs = ConstraintSet(
        model,
        [Implicit.equal_to_zero(pos), Implicit(wrong, (Comparison.EQUAL_TO_ZERO,) * 6, priority=1)],
    )
    on_level_0 = ConstraintSet(model, [Implicit.equal_to_zero(pos)])
    start = next(r.q for r in (on_level_0.project(scene.random_q(rng)) for _ in range(20)) if r.success)
    res = cs.project(start)
    assert not res.success  # level 1 cannot vanish
    assert np.linalg.norm(pos.value(res.q)) < cs.settings.error_threshold
    assert np.linalg.norm(wrong.value(res.q)[:3]) == pytest.approx(0.1, abs=1e-3)


def test_inequality_rows(scene, rng):
    """Box centre z >= 0.3 and <= 0.35 (Superior / Inferior), x = 0.1."""
    model = scene.model
    f = Transformation(model, "box/base_link", None, None, (True, False, True, False, False, False))
    lo = ConstraintSet(model, [Implicit(f, (Comparison.EQUAL_TO_ZERO, Comparison.SUPERIOR))])
    lo.set_rhs(f.name, [0.0, 0.3])
    hi = lo.copy()
    for _ in range(5):
        q = scene.random_q(rng)
        res = lo.project(q)
        assert res.success and res.q[6] == pytest.approx(0.0, abs=1e-4)
        assert res.q[8] >= 0.3 - 1e-4
        if q[8] >= 0.3:
            assert res.q[8] == pytest.approx(q[8], abs=1e-9)  # inactive row: untouched
    both = ConstraintSet(model, [Implicit(f, (Comparison.INFERIOR, Comparison.INFERIOR))])
    both.set_rhs(f.name, [0.1, 0.05])
    res = both.project(scene.random_q(rng))
    assert res.success and res.q[6] <= 0.1 + 1e-4 and res.q[8] <= 0.05 + 1e-4
    assert hi.rhs(f.name)[1] == 0.3


def test_locked_joint_free_flyer_value(scene, rng):
    q_ref = scene.random_q(rng)
    model = scene.model
    implicit_lock = ConstraintSet(model, [Implicit.equal_to_zero(LockedJoint(model, "box/root_joint", q_ref[6:13]))])
    res = implicit_lock.project(scene.random_q(rng))
    assert res.success
    np.testing.assert_allclose(res.q[6:9], q_ref[6:9], atol=1e-5)
    assert abs(abs(res.q[9:13] @ q_ref[9:13]) - 1) < 1e-8
    param = ExplicitLockedJoint(model, "elbow_joint", [0.0], parameterizable=True)
    cs = ConstraintSet(model, [], [param]).with_rhs_from(q_ref)
    np.testing.assert_allclose(cs.project(scene.random_q(rng)).q[2], q_ref[2])


def test_relative_pose_explicit_with_parameter_rows(scene, rng):
    """A partial grasp's complement made a leaf: the relative pose is the one of q0."""
    model = scene.model
    comp = (Comparison.EQUAL_TO_ZERO,) * 3 + (Comparison.EQUALITY,) + (Comparison.EQUAL_TO_ZERO,) * 2
    e = ExplicitRelativePose(model, scene.gripper, scene.handle, comparison=comp, name="holds")
    q0 = scene.random_q(rng)
    data = model.createData()
    pin.framesForwardKinematics(model, data, q0)
    # q0 with the box rotated about the handle x axis by 0.4 rad from the full grasp
    oMh = data.oMf[scene.gripper] * pin.SE3(pin.utils.rotate("x", 0.4), np.zeros(3))
    q0[6:13] = pin.SE3ToXYZQUAT(oMh * model.frames[scene.handle].placement.inverse())
    cs = ConstraintSet(model, [], [e]).with_rhs_from(q0)
    np.testing.assert_allclose(cs.rhs("holds"), [0, 0, 0, 0.4, 0, 0], atol=1e-12)
    q = cs.project(scene.random_q(rng)).q
    masked = grasp_fn(scene, (True, True, True, False, True, True)).value(q)
    assert np.linalg.norm(masked) < 1e-10
    assert grasp_fn(scene).value(q)[3] == pytest.approx(0.4, abs=1e-10)


def test_preplacement_lifts_by_distance(scene, rng):
    model = scene.model
    pre = preplacement(model, [scene.box_bottom], [scene.table], 0.05)
    res = ConstraintSet(model, [Implicit.equal_to_zero(pre)]).project(scene.random_q(rng))
    assert res.success
    assert res.q[8] == pytest.approx(0.02 + 1e-4 + 0.05, abs=1e-4)


def test_rejects_bad_inputs(scene):
    model = scene.model
    f = grasp_fn(scene)
    with pytest.raises(ValueError):
        Implicit(f, (Comparison.EQUAL_TO_ZERO,) * 5)
    with pytest.raises(ValueError):
        ConstraintSet(model, [Implicit.equal_to_zero(f), Implicit.equal_to_zero(f)])
    with pytest.raises(KeyError):
        grasp(model, "no such frame", scene.handle)
    with pytest.raises(ValueError):
        ExplicitRelativePose(model, scene.handle, scene.gripper)  # gripper is not on a free-flyer


def test_converted_explicit_in_a_state_leaves_its_parameters_free(scene, rng):
    """Grasp (explicit) and placement (converted) of the box, the placement's rhs taken
    from the input: the box may end anywhere on the table, not only under its input."""
    model = scene.model
    eg = explicit_grasp(model, scene.gripper, scene.handle)
    ep = ExplicitPlacement(model, [scene.box_bottom], [scene.table])
    state = ConstraintSet(model, [], [eg, ep], rhs_from_input=[ep.name])
    assert state.converted == (ep,)
    assert [c.name for c in state.implicit] == [ep.name]  # the Placement rows only
    leaf_like = ConstraintSet(model, [], [eg, ep])
    moved, done = 0, 0
    for _ in range(10):
        q = scene.random_q(rng)
        res = state.project(q)
        if not res.success:
            continue
        done += 1
        assert np.linalg.norm(grasp_fn(scene).value(res.q)) < 1e-10
        assert np.linalg.norm(placement(scene).value(res.q)) < 1e-4
        leaf_like.set_rhs_from(q)
        moved += not leaf_like.is_satisfied(res.q)
    assert done >= 3 and moved >= 1


def test_start_angles_wrapped_or_clamped(scene, rng):
    model = scene.model
    q_ref = scene.random_q(rng)
    cs = ConstraintSet(model, [Implicit.equal_to_zero(LockedJoint(model, "box/root_joint", q_ref[6:13]))])
    q = scene.random_q(rng)
    q[5] = 5.0  # wrist_3, bounds [-pi, pi]
    q[4] = -7.0  # out by more than a turn below: -7 + 2 pi is inside
    res = cs.project(q)
    assert res.success
    assert res.q[5] == pytest.approx(5.0 - 2 * np.pi) and res.q[4] == pytest.approx(-7.0 + 2 * np.pi)
    clamped = cs.project(q, wrap_angles=False)
    assert clamped.q[5] == pytest.approx(np.pi) and clamped.q[4] == pytest.approx(-np.pi)


def test_object_held_where_it_lies_in_the_world(scene, rng):
    """ExplicitRelativePose from the world, all rows parameters: the box keeps the pose of
    the configuration the leaf was taken from."""
    model = scene.model
    stays = ExplicitRelativePose(model, None, "box/base_link", comparison=(Comparison.EQUALITY,) * 6, name="stays")
    assert stays.input_joints == frozenset()
    q0 = scene.random_q(rng)
    leaf = ConstraintSet(model, [], [stays]).with_rhs_from(q0)
    res = leaf.project(scene.random_q(rng))
    assert res.success and res.iterations == 0
    np.testing.assert_allclose(res.q[6:9], q0[6:9], atol=1e-12)
    assert abs(abs(res.q[9:13] @ q0[9:13]) - 1) < 1e-12


def test_state_with_pregrasp_lets_newton_choose_the_leaf(scene, rng):
    """Pregrasp + placement (explicit, rhs from input): slid by Newton from leaf to leaf
    the box may move on the table (and stays placed), kept explicit it stays under its
    input."""
    model = scene.model
    pg = Implicit.equal_to_zero(pregrasp(model, scene.gripper, scene.handle, scene.clearance))
    ep = ExplicitPlacement(model, [scene.box_bottom], [scene.table])
    solved = ConstraintSet(model, [pg], [ep], rhs_from_input=[ep.name])
    pinned = ConstraintSet(model, [pg], [ep], rhs_from_input=[ep.name], solve_states=False)
    assert solved.sliding == (ep,) and [c.name for c in solved.implicit] == [pg.name, f"{ep.name}/inside"]
    assert len(solved.free_columns) == 6
    assert pinned.explicit == (ep,)
    Q = [scene.random_q(rng) for _ in range(30)]
    ok_solved = ok_pinned = 0
    for q in Q:
        a, b = solved.project(q), pinned.project(q)
        ok_solved += a.success
        if a.success:  # on the table (plane and normals exactly, the centre over it)
            f = placement(scene).value(a.q)
            assert np.abs(f[[0, 3, 4]]).max() < 1e-9 and np.linalg.norm(f[1:3]) < 1e-4
            assert solved.residual(a.q) < solved.settings.error_threshold
        ok_pinned += b.success
        if b.success:  # pinned: the box where the input's projection on the table is
            leaf = ConstraintSet(model, [], [ep], rhs_from_input=[ep.name]).project(q).q
            np.testing.assert_allclose(b.q[6:13], leaf[6:13], atol=1e-9)
    assert ok_solved > ok_pinned


def test_sliding_object_moves_on_its_support(scene, rng):
    """A step along the sliding variables keeps the box placed (plane and normals exactly)
    and ``free_tangent`` reads them back from a tangent vector along the basis."""
    model = scene.model
    pg = Implicit.equal_to_zero(pregrasp(model, scene.gripper, scene.handle, scene.clearance))
    ep = ExplicitPlacement(model, [scene.box_bottom], [scene.table])
    cs = ConstraintSet(model, [pg], [ep], rhs_from_input=[ep.name])
    f = placement(scene)
    for _ in range(5):
        q = scene.random_q(rng)
        cs.set_rhs_from(q, [ep.name])
        q = cs.start(q)
        assert np.abs(f.value(q)[[0, 3, 4]]).max() < 1e-12
        a = rng.uniform(-0.05, 0.05, 3)
        delta = np.concatenate([np.zeros(6), a])
        moved = cs.step(q, delta)
        assert np.abs(f.value(moved)[[0, 3, 4]]).max() < 1e-12
        assert np.linalg.norm(moved[6:8] - q[6:8]) > 1e-3  # it did slide
        v = pin.difference(model, q, moved)
        np.testing.assert_allclose(cs.free_tangent(q, v)[6:], a, atol=1e-3 * np.abs(a).max())


def test_unnormalized_sample_quaternion(scene, rng):
    cs = ConstraintSet(scene.model, [Implicit.equal_to_zero(placement(scene))])
    q = scene.random_q(rng)
    q[9:13] *= 3.0
    res = cs.project(q)
    assert res.success and np.linalg.norm(res.q[9:13]) == pytest.approx(1.0, abs=1e-12)


def test_copies_with_own_workspace_run_in_threads(scene, rng):
    from concurrent.futures import ThreadPoolExecutor

    model = scene.model
    ep = ExplicitPlacement(model, [scene.box_bottom], [scene.table])
    pg = Implicit.equal_to_zero(pregrasp(model, scene.gripper, scene.handle, scene.clearance))
    cs = ConstraintSet(model, [pg], [ep], rhs_from_input=[ep.name], solve_states=False)
    Q = [scene.random_q(rng) for _ in range(16)]
    expected = [cs.project(q).q for q in Q]

    def run(chunk):
        mine = cs.copy(own_workspace=True)
        return [mine.project(q).q for q in chunk]

    with ThreadPoolExecutor(2) as pool:
        a, b = pool.map(run, (Q[0::2], Q[1::2]))
    got = [None] * len(Q)
    got[0::2], got[1::2] = a, b
    for x, y in zip(got, expected):
        np.testing.assert_array_equal(x, y)


def test_jacobians_completed_after_the_errors_are_the_full_evaluation(scene, rng):
    """``levels(q, False)`` then ``jacobians`` gives ``levels(q, True)`` bit for bit (the
    solver completes the Jacobians only where a step needs them), also for a level that
    reads no substituted output (its Jacobian is taken on the free columns, not through
    the chain rule) next to one that does."""
    model = scene.model
    cs = ConstraintSet(
        model,
        [Implicit.equal_to_zero(placement(scene), priority=0),
         Implicit.equal_to_zero(Transformation(model, scene.gripper, mask=(False, False, True) + (False,) * 3),
                                priority=1)],
        [explicit_grasp(model, scene.gripper, scene.handle)],
    )
    for _ in range(3):
        q = cs.apply_explicit(scene.random_q(rng))
        full = cs.levels(q, jacobian=True)
        lazy = cs.jacobians(q, cs.levels(q, jacobian=False))
        for (e1, J1), (e2, J2) in zip(full, lazy):
            assert np.array_equal(e1, e2) and np.array_equal(J1, J2)
        # the gripper's height reads no box column: the same as the chain rule's J T
        kin = cs._kin
        kin.update(q, jacobians=True)
        J_gripper = cs.implicit[1].function.evaluate(kin, True)[1]
        np.testing.assert_array_equal(full[1][1], J_gripper @ cs._explicit_chain(kin))
        # another configuration evaluated in between: a full evaluation, not a stale one
        cs.levels(cs.apply_explicit(scene.random_q(rng)), jacobian=False)
        for (e1, J1), (e2, J2) in zip(full, cs.jacobians(q, [(e, None) for e, _ in full])):
            assert np.array_equal(J1, J2)


def test_levels_returned_only_when_asked(scene, rng):
    model = scene.model
    cs = ConstraintSet(model, [Implicit.equal_to_zero(grasp_fn(scene))])
    q = scene.random_q(rng)
    plain, asked = cs.project(q), cs.project(q, with_levels=True)
    assert plain.success and asked.success and np.array_equal(plain.q, asked.q)
    assert plain.levels is None
    (e, J), = asked.levels
    (e_ref, J_ref), = cs.levels(asked.q, jacobian=True)
    assert np.array_equal(e, e_ref) and np.array_equal(J, J_ref)


def test_levels_after_a_substitution_match_a_fresh_evaluation(scene, rng):
    """A set whose implicit constraints read no substituted output (the gripper's height
    while it holds the box) evaluates its levels from the forward kinematics of the
    substitution: the same errors and Jacobians as from a fresh one, also after ``q``
    was changed in place since."""
    model = scene.model
    height = Transformation(model, scene.gripper, mask=(False, False, True) + (False,) * 3)
    cs = ConstraintSet(model, [Implicit.equal_to_zero(height)], [explicit_grasp(model, scene.gripper, scene.handle)])
    fresh = ConstraintSet(model, [Implicit.equal_to_zero(height)], [explicit_grasp(model, scene.gripper, scene.handle)])
    for _ in range(3):
        q = cs.start(scene.random_q(rng))
        for jacobian in (False, True):
            q_step = cs.step(q, rng.normal(size=cs.free_columns.size) * 0.1)
            assert cs._kinematics_of is not None  # what levels starts from
            (e, J), = cs.levels(q_step, jacobian)
            (e_ref, J_ref), = fresh.levels(q_step.copy(), jacobian)
            assert np.array_equal(e, e_ref) and (J is None or np.array_equal(J, J_ref))
        q_moved = cs.step(q, np.zeros(cs.free_columns.size))
        q_moved[0] += 0.3  # in place: the substitution's kinematics no longer hold
        (e, _), = cs.levels(q_moved, False)
        assert np.array_equal(e, fresh.levels(q_moved.copy(), False)[0][0])


def test_explicit_pose_cache_by_rhs_value(scene, rng):
    """Two leaves of one explicit constraint (their own rhs arrays, equal or not) give the
    configurations their rhs say, whatever the order they are used in."""
    model = scene.model
    e = ExplicitRelativePose(model, None, scene.handle, comparison=(Comparison.EQUALITY,) * 6, name="box where it is")
    a, b = scene.random_q(rng), scene.random_q(rng)
    leaf_a = ConstraintSet(model, [], [e]).with_rhs_from(a)
    leaf_a2, leaf_b = leaf_a.copy(), ConstraintSet(model, [], [e]).with_rhs_from(b)
    for cs, q in ((leaf_a, a), (leaf_b, b), (leaf_a2, a), (leaf_b, b), (leaf_a, a)):
        out = cs.apply_explicit(scene.random_q(rng))
        np.testing.assert_allclose(out[6:9], q[6:9], atol=1e-12)
        assert abs(abs(out[9:13] @ q[9:13]) - 1.0) < 1e-12

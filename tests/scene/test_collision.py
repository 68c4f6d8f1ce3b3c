"""Collision queries on the bundled scenes: which pairs exist, and which bodies a
colliding configuration names."""

from __future__ import annotations

import dataclasses

import coal
import numpy as np
import pinocchio as pin

from manipulation.scene import CollisionChecker, Scene


def with_object_at(scene: Scene, q: np.ndarray, obj: str, xyz) -> np.ndarray:
    q = q.copy()
    i = scene.objects[obj].idx_q
    q[i:i + 3] = xyz
    return q


def owner_pairs(contacts) -> set[frozenset[str]]:
    return {frozenset((c.owner_a, c.owner_b)) for c in contacts}


def geometry_pairs(scene: Scene) -> set[frozenset[str]]:
    names = [g.name for g in scene.geom.geometryObjects]
    return {frozenset((names[p.first], names[p.second])) for p in scene.geom.collisionPairs}


def test_init_and_goal_are_collision_free(any_scene: Scene) -> None:
    checker = CollisionChecker(any_scene)
    assert checker.contacts(any_scene.q_init) == []
    assert checker.contacts(any_scene.q_goal) == []
    assert checker.is_collision_free(any_scene.q_init)


def test_box_pushed_into_the_table_names_box_and_table(ur3: Scene) -> None:
    q = with_object_at(ur3, ur3.q_init, "box", [0.25, 0.05, 0.01])  # 1 cm into the top
    contacts = CollisionChecker(ur3).contacts(q)
    assert [(c.geometry_a, c.geometry_b, c.owner_a, c.owner_b) for c in contacts] == [("box/shape", "table/shape", "box", "table")]
    assert str(contacts[0]) == "box/shape <-> table/shape"
    assert not CollisionChecker(ur3).is_collision_free(q)


def test_box_inside_the_gripper_names_the_arm(ur3: Scene) -> None:
    checker = CollisionChecker(ur3)
    data = ur3.model.createData()
    pin.framesForwardKinematics(ur3.model, data, ur3.q_init)
    tool0 = data.oMf[ur3.model.getFrameId("ur3/tool0")]
    finger = tool0.act(np.array([0.03, 0.0, 0.035]))  # centre of one finger of ur3_gripper
    contacts = checker.contacts(with_object_at(ur3, ur3.q_init, "box", finger))
    assert owner_pairs(contacts) == {frozenset(("box", "ur3"))}
    assert {c.geometry_a if c.owner_a == "ur3" else c.geometry_b for c in contacts} <= {f"ur3/tool0_{i}" for i in range(3)} | {"ur3/wrist_3_link_0", "ur3/ee_link_0"}


def test_two_spheres_at_one_place_collide_with_each_other(spheres: Scene) -> None:
    q = with_object_at(spheres, spheres.q_init, "sphere1", [0.21, 0.005, 0.02])
    assert owner_pairs(CollisionChecker(spheres).contacts(q)) == {frozenset(("sphere0", "sphere1"))}


def test_folded_elbow_is_a_self_collision(ur3: Scene) -> None:
    q = ur3.q_init.copy()
    q[2] = 2.6  # elbow at its upper bound: the wrist folds onto the upper arm
    contacts = CollisionChecker(ur3).contacts(q)
    assert contacts and owner_pairs(contacts) == {frozenset(("ur3",))}
    assert {frozenset((c.geometry_a, c.geometry_b)) for c in contacts} >= {frozenset(("ur3/upper_arm_link_0", "ur3/wrist_2_link_0"))}


def test_stretched_arms_collide_with_each_other(dual: Scene) -> None:
    q = dual.q_init.copy()
    q[0:12] = 0.0  # both arms horizontal, pointing at each other, 0.8 m apart
    assert owner_pairs(CollisionChecker(dual).contacts(q)) == {frozenset(("left", "right"))}


def test_deep_centred_overlap_after_a_far_query_is_reported(ur3: Scene) -> None:
    # a GJK guess cached by a far query must not hide a symmetric overlap
    checker = CollisionChecker(ur3)
    assert checker.contacts(with_object_at(ur3, ur3.q_init, "box", [0.9, 0.9, 0.9])) == []
    centred = with_object_at(ur3, ur3.q_init, "box", [0.2, 0.0, -0.011])  # the table's centre
    assert owner_pairs(checker.contacts(centred)) == {frozenset(("box", "table"))}


def test_switched_off_pairs_are_not_reported(ur3: Scene) -> None:
    checker = CollisionChecker(ur3)
    q = with_object_at(ur3, ur3.q_init, "box", [0.25, 0.05, 0.01])
    between = checker.pair_indices_between("box", "table")
    assert len(between) == 1
    active = np.ones(len(ur3.geom.collisionPairs), dtype=bool)
    active[between] = False
    checker.set_active_pairs(active)
    assert checker.contacts(q) == []
    assert checker.is_collision_free(q)


def test_pairs_cover_bodies_but_not_the_fixed_environment(dual: Scene) -> None:
    pairs = geometry_pairs(dual)
    assert frozenset(("left_table/shape", "right_table/shape")) not in pairs
    assert frozenset(("left/wrist_3_link_0", "right/wrist_3_link_0")) in pairs
    for robot in ("left", "right"):
        assert frozenset((f"{robot}/tool0_0", "bar/shape")) in pairs
        assert frozenset((f"{robot}/base_link_0", "left_table/shape")) in pairs
        # the SRDF disables base_link/shoulder_link; upper arm/wrist 2 stays checked
        assert frozenset((f"{robot}/base_link_0", f"{robot}/shoulder_link_0")) not in pairs
        assert frozenset((f"{robot}/upper_arm_link_0", f"{robot}/wrist_2_link_0")) in pairs
        # geometries of one rigid link are never checked against each other
        assert frozenset((f"{robot}/tool0_0", f"{robot}/tool0_1")) not in pairs


def test_no_pair_inside_one_object_or_between_environment_bodies(any_scene: Scene) -> None:
    owners, kinds = any_scene.geometry_owner, any_scene.owner_kind
    for p in any_scene.geom.collisionPairs:
        a, b = owners[p.first], owners[p.second]
        assert not (kinds[a] == kinds[b] == "environment")
        assert a != b or kinds[a] == "robot"


def _pairwise_free(checker: CollisionChecker, q: np.ndarray) -> bool:
    return not pin.computeCollisions(checker.model, checker.data, checker.geom, checker.gdata, q, True)


def test_broad_phase_answers_as_the_pairwise_loop(dual: Scene) -> None:
    # margins set and pairs switched off after the checker is built: the broad phase
    # grows its boxes by the margins and skips the pairs at each query
    checker = CollisionChecker(dual)
    assert checker._broad is not None
    rng = np.random.default_rng(3)
    for margin, off in ((0.0, 0), (0.02, 0), (0.05, 40)):
        active = np.ones(len(dual.geom.collisionPairs), dtype=bool)
        active[rng.choice(active.size, off, replace=False)] = False
        checker.set_active_pairs(active)
        for req in checker.gdata.collisionRequests:
            req.security_margin = margin
        answers = []
        for scale in (0.02, 0.1, 0.4):
            for _ in range(60):
                q = pin.integrate(dual.model, dual.q_init, rng.normal(size=dual.model.nv) * scale)
                answers.append(checker.is_collision_free(q))
                assert answers[-1] == _pairwise_free(checker, q)
        assert 0 < sum(answers) < len(answers)  # both answers were put to the test


def test_broad_phase_keeps_the_margin_and_skips_pairs_switched_off(ur3: Scene) -> None:
    checker = CollisionChecker(ur3)
    above = with_object_at(ur3, ur3.q_init, "box", [0.25, 0.05, 0.02 + 0.005])  # 5 mm over the top
    assert checker.is_collision_free(above)
    for req in checker.gdata.collisionRequests:
        req.security_margin = 0.01
    assert not checker.is_collision_free(above)
    for req in checker.gdata.collisionRequests:
        req.security_margin = 0.0
    into = with_object_at(ur3, ur3.q_init, "box", [0.25, 0.05, 0.01])
    active = np.ones(len(ur3.geom.collisionPairs), dtype=bool)
    active[checker.pair_indices_between("box", "table")] = False
    assert not checker.is_collision_free(into)
    checker.set_active_pairs(active)
    assert checker.is_collision_free(into)


def test_a_flat_geometry_is_checked_pair_by_pair(ur3: Scene) -> None:
    # pinocchio's broad phase drops a box without volume from every pair: such a scene
    # is answered by the pairwise loop
    geom = ur3.geom.copy()
    table = geom.geometryObjects[geom.getGeometryId("table/shape")]
    table.geometry = coal.Box(1.0, 1.0, 0.0)
    flat = dataclasses.replace(ur3, geom=geom)
    checker = CollisionChecker(flat)
    assert checker._broad is None
    top = float(table.placement.translation[2])
    assert not checker.is_collision_free(with_object_at(flat, flat.q_init, "box", [*table.placement.translation[:2], top]))

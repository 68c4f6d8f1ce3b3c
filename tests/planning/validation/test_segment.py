import numpy as np
import pinocchio as pin

from manipulation.planning.validation.segment import MotionBound, SegmentValidator
from ..conftest import scene_of


def _corners(go) -> np.ndarray:
    c, r = np.asarray(go.geometry.aabb_center), go.geometry.aabb_radius
    return c + r / np.sqrt(3) * np.array([[x, y, z] for x in (-1, 1) for y in (-1, 1) for z in (-1, 1)])


def test_bound_exceeds_every_point_displacement(box_table) -> None:
    scene = box_table
    model, data, geom = scene.model, scene.model.createData(), scene.geom
    gdata = pin.GeometryData(geom)
    bound = MotionBound(model, geom)
    rng = np.random.default_rng(1)
    for _ in range(20):
        q0, q1 = pin.randomConfiguration(model), pin.randomConfiguration(model)
        q1 = pin.interpolate(model, q0, q1, rng.uniform(0.01, 0.3))
        B = bound(q0, q1)
        pts = []
        for s in np.linspace(0, 1, 41):
            pin.updateGeometryPlacements(model, data, geom, gdata, pin.interpolate(model, q0, q1, s))
            pts.append(np.concatenate([_corners(go) @ gdata.oMg[g].rotation.T + gdata.oMg[g].translation
                                       for g, go in enumerate(geom.geometryObjects)]))
        travelled = np.max(np.sum(np.linalg.norm(np.diff(np.array(pts), axis=0), axis=2), axis=0))
        assert travelled <= B + 1e-9


def test_pair_bound_exceeds_every_change_of_a_pair_distance() -> None:
    # on an arm, the joints above both links of a pair move neither relative to the other:
    # the pair bound leaves them out and must still hold
    scene = scene_of("ur3_spheres")
    model, data, geom = scene.model, scene.model.createData(), scene.geom
    gdata = pin.GeometryData(geom)
    a = np.array([p.first for p in geom.collisionPairs])
    b = np.array([p.second for p in geom.collisionPairs])
    bound = MotionBound(model, geom)
    pair_bound = bound.relative(a, b)
    rng = np.random.default_rng(2)
    tighter = 0
    for _ in range(20):
        q0, q1 = pin.randomConfiguration(model), pin.randomConfiguration(model)
        q1 = pin.interpolate(model, q0, q1, rng.uniform(0.01, 0.2))
        per_pair, per_geometry = pair_bound(pin.difference(model, q0, q1))
        distances = []
        for s in np.linspace(0, 1, 21):
            pin.computeDistances(model, data, geom, gdata, pin.interpolate(model, q0, q1, s))
            distances.append([r.min_distance for r in gdata.distanceResults])
        change = np.max(np.abs(np.array(distances) - distances[0]), axis=0)
        assert np.all(change <= per_pair + 1e-9)
        assert np.all(per_pair <= per_geometry[a] + per_geometry[b] + 1e-12)
        tighter += int(np.any(per_pair < 0.5 * (per_geometry[a] + per_geometry[b])))
    assert tighter > 0  # the self-collision pairs gain


def test_a_geometry_moves_relative_to_a_joint_body_within_its_bound() -> None:
    # dual_arm_carry: links of one arm about the other arm's wrist (up the first arm, down
    # the second) and about their own arm's wrist (the inverted chain below them)
    scene = scene_of("dual_arm_carry")
    model, data, geom = scene.model, scene.model.createData(), scene.geom
    gdata = pin.GeometryData(geom)
    bound = MotionBound(model, geom)
    rng = np.random.default_rng(2)
    cases = [(geom.getGeometryId(f"{arm}/{link}_0"), model.getJointId(f"{wrist}/wrist_3_joint"))
             for arm in ("left", "right") for link in ("upper_arm_link", "wrist_2_link", "wrist_3_link")
             for wrist in ("left", "right")]
    for _ in range(10):
        q0, q1 = pin.randomConfiguration(model), pin.randomConfiguration(model)
        q1 = pin.interpolate(model, q0, q1, rng.uniform(0.01, 0.3))
        lin, ang = bound.joint_speeds(pin.difference(model, q0, q1))
        for g, c in cases:
            about = bound.about(g, c)
            assert about is not None
            B = float(about[0] @ lin + about[1] @ ang)
            pts = []
            for s in np.linspace(0, 1, 41):
                pin.updateGeometryPlacements(model, data, geom, gdata, pin.interpolate(model, q0, q1, s))
                M = data.oMi[c].actInv(gdata.oMg[g])  # the geometry in the joint's frame
                pts.append(_corners(geom.geometryObjects[g]) @ M.rotation.T + M.translation)
            travelled = np.max(np.sum(np.linalg.norm(np.diff(np.array(pts), axis=0), axis=2), axis=0))
            assert travelled <= B + 1e-9
            if geom.geometryObjects[g].parentJoint == c:
                assert B == 0.0


def test_segment_through_the_table_is_rejected(box_table) -> None:
    v = SegmentValidator(box_table, 0.005)
    q0 = box_table.q_init.copy()
    q1 = q0.copy()
    q1[1] = 0.0  # shoulder lift to the horizontal: the forearm sweeps through the table
    q1[2] = 1.2
    assert v.is_free(q0)
    assert not v.is_valid_segment(q0, q1)
    s = v.first_invalid(q0, q1)
    assert s is not None and 0 < s <= 1
    assert v.intervals(q0, q1) >= v.bound(q0, q1) / 0.005


def test_continuous_validation_never_accepts_a_colliding_segment(box_table) -> None:
    """Against a 1 mm sampling of the same (convex hull) geometry."""
    from manipulation.planning.validation.segment import ContinuousValidator, with_convex_hulls

    hulls = with_convex_hulls(box_table)
    continuous, fine = ContinuousValidator(hulls, 0.005), SegmentValidator(hulls, 0.001)
    rng = np.random.default_rng(3)
    model, rejected = box_table.model, 0
    for _ in range(60):
        q0 = box_table.q_init.copy()
        q0[:6] += rng.uniform(-0.6, 0.6, 6)
        q1 = q0.copy()
        q1[:6] += rng.uniform(-1.0, 1.0, 6)
        if not fine.is_free(q0):
            continue
        if not fine.is_valid_segment(q0, q1):
            rejected += 1
            assert not continuous.is_valid_path(np.array([q0, q1]))
    assert rejected > 5  # the fixture does exercise collisions
    assert continuous.distance_queries > 0


def test_bounds_carried_along_a_path_never_accept_a_colliding_path(box_table) -> None:
    """Paths of several pieces, whose distance bounds carry from piece to piece and of
    which only the pairs that limit the step are measured again, against a 1 mm sampling."""
    from manipulation.planning.validation.segment import ContinuousValidator, with_convex_hulls

    hulls = with_convex_hulls(box_table)
    continuous, fine = ContinuousValidator(hulls, 0.005), SegmentValidator(hulls, 0.001)
    rejected, accepted = _against_fine_sampling(continuous, fine, box_table.q_init, slice(0, 6), 0.4,
                                                np.random.default_rng(5), 60)
    assert rejected > 3 and accepted > 3
    # some queries measured a few pairs only
    assert continuous.pair_distances < continuous.distance_queries * len(continuous._pairs)


def _min_distance_along(checker, model, q0, q1, mask, samples: int = 200) -> float:
    out = np.inf
    for s in np.linspace(0.0, 1.0, samples + 1):
        pin.computeDistances(checker.model, checker.data, checker.geom, checker.gdata, pin.interpolate(model, q0, q1, s))
        d = np.array([r.min_distance for r in checker.gdata.distanceResults])
        out = min(out, float(np.min(d[mask], initial=np.inf)))
    return out


def test_a_view_with_margins_never_accepts_a_segment_closer_than_its_margin(box_table) -> None:
    """Both validators, against a fine sampling of the distances of the same geometry: an
    accepted segment keeps every margin pair at least the margin apart everywhere, and
    segments that are collision-free but come closer than the margin are refused."""
    from manipulation.planning.validation.segment import ContinuousValidator, with_convex_hulls

    hulls = with_convex_hulls(box_table)
    margin = 0.02
    continuous, discrete = ContinuousValidator(hulls, 0.005), SegmentValidator(hulls, 0.005)
    # the pairs with a robot link: the box on the table is 1 mm from it and stays there
    still = {0, box_table.objects["box"].joint_id}
    geoms = hulls.geom.geometryObjects
    mask = np.array([not (geoms[p.first].parentJoint in still and geoms[p.second].parentJoint in still)
                     for p in hulls.geom.collisionPairs])
    margins = np.where(mask, margin, 0.0)
    views = continuous.with_margin(margins), discrete.with_margin(margins)
    rng = np.random.default_rng(4)
    model, refused_free, accepted = box_table.model, 0, 0
    for _ in range(100):
        q0 = box_table.q_init.copy()
        q0[:6] += rng.uniform(-0.8, 0.8, 6)
        q1 = q0.copy()
        q1[:6] += rng.uniform(-0.3, 0.3, 6)
        if not views[0].is_free(q0):
            continue
        closest = _min_distance_along(continuous.checker, model, q0, q1, mask)
        for view in views:
            if view.is_valid_path(np.array([q0, q1]), check_start=False):
                assert closest >= margin - 1e-6
                accepted += 1
        refused_free += int(0.0 < closest < margin and continuous.is_valid_segment(q0, q1))
    assert refused_free >= 3 and accepted > 10  # the fixture does come closer than the margin without collisions


def test_a_configuration_is_free_with_a_margin_only_as_far_as_its_closest_pair(box_table) -> None:
    v = SegmentValidator(box_table, 0.005)
    q = box_table.q_init
    c = v.checker
    pin.computeDistances(c.model, c.data, c.geom, c.gdata, q)
    active = np.asarray(c.gdata.activeCollisionPairs, dtype=bool)
    d = np.array([r.min_distance for r in c.gdata.distanceResults])
    k = int(np.argmin(np.where(active, d, np.inf)))
    below, above = np.zeros(len(d)), np.zeros(len(d))
    below[k], above[k] = 0.9 * d[k], 1.1 * d[k]
    assert v.with_margin(below).is_free(q) and v.with_margin(below).closest_pair(q) is None
    pair, distance = v.with_margin(above).closest_pair(q)
    assert not v.with_margin(above).is_free(q) and abs(distance - d[k]) < 1e-9
    p = c.geom.collisionPairs[k]
    assert pair == f"{c.geom.geometryObjects[p.first].name} <-> {c.geom.geometryObjects[p.second].name}"
    assert v.with_margin(np.zeros(len(d))) is v


def test_a_rigid_pair_close_to_contact_is_resolved_without_sampling_the_robot(monkeypatch) -> None:
    """Romeo's left wrist holds the placard 0.6 mm away: on the leaf of that grasp the pair
    drifts by at most the chord's deviation, and when twice that is within the step the
    pair is checked at the distances measured anyway; a drift past half the step (a
    coarse leaf) falls back to samples of every pair, as before."""
    from manipulation.planning.leaves.base import LeafMotion
    from manipulation.planning.problem import PlanningProblem
    from manipulation.planning.validation.segment import ContinuousValidator

    pp = PlanningProblem.of(scene_of("romeo_placard"), seed=0, timeout=30)
    loop = next(t for t in pp.graph.out_transitions(pp.start_state) if t.is_loop)
    cs = pp.constraints.path(loop.name, pp.q_start)
    motion = LeafMotion.of(cs, pp.q_start, pp.settings.projection_step, pp.yaw_bounds)
    validator, rigid = pp.leaf_validator(loop.name, motion)
    assert isinstance(validator, ContinuousValidator) and 2 * validator.rigid_drift <= validator.step
    guess = pp.q_start.copy()
    guess[pp.scene.robot_slice()] += np.random.default_rng(0).uniform(-0.05, 0.05, pp.scene.robot_slice().stop)
    path = motion.straight(pp.q_start, cs.project(guess).q)
    assert path is not None and len(path) > 2
    fallbacks = []
    original = ContinuousValidator._discrete_rest
    monkeypatch.setattr(ContinuousValidator, "_discrete_rest", lambda self, *a: fallbacks.append(a) or original(self, *a))
    assert validator.is_valid_path(path, check_start=False, rigid=rigid)
    assert fallbacks == []
    coarse = validator.with_rigid_drift(0.6 * validator.step)
    assert coarse.is_valid_path(path, check_start=False, rigid=rigid)
    assert fallbacks


def test_samples_near_contact_that_check_only_the_close_pairs_never_accept_a_colliding_segment(monkeypatch) -> None:
    """Where the distances stop paying (close to contact), the samples check only the pairs
    whose bounds do not certify the rest of the piece: against a 1 mm sampling of every
    pair, on panda_box near its table."""
    from manipulation.planning.validation.segment import ContinuousValidator, with_convex_hulls

    scene = scene_of("panda_box")
    hulls = with_convex_hulls(scene)
    continuous, fine = ContinuousValidator(hulls, 0.005), SegmentValidator(hulls, 0.001)
    subsets = []
    original = ContinuousValidator._pairs_free
    monkeypatch.setattr(ContinuousValidator, "_pairs_free", lambda self, q, pairs: subsets.append(len(pairs)) or original(self, q, pairs))
    rng, r = np.random.default_rng(3), scene.robot_slice()
    rejected = 0
    for _ in range(200):
        q0 = scene.q_init.copy()
        q0[r] += rng.uniform(-0.6, 0.6, r.stop)
        q1 = q0.copy()
        q1[r] += rng.uniform(-0.3, 0.3, r.stop)
        if not fine.is_free(q0):
            continue
        if not fine.is_valid_segment(q0, q1):
            rejected += 1
            assert not continuous.is_valid_path(np.array([q0, q1]))
        else:
            continuous.is_valid_path(np.array([q0, q1]))
    assert rejected >= 3 and subsets and max(subsets) < len(continuous._pair_ids)


def test_bounds_carried_past_samples_near_contact_never_accept_a_colliding_path(monkeypatch) -> None:
    """After a piece checked by samples near contact, the next piece starts from the other
    pairs' carried bounds and measures only the close pairs again (no query of every
    pair): paths of several pieces on panda_box near its table, against a 1 mm sampling."""
    from manipulation.planning.validation.segment import ContinuousValidator, with_convex_hulls

    scene = scene_of("panda_box")
    hulls = with_convex_hulls(scene)
    continuous, fine = ContinuousValidator(hulls, 0.005), SegmentValidator(hulls, 0.001)
    events: list[str] = []
    for name, tag in (("_discrete_rest", "sampled"), ("_refresh", "refresh"), ("_query", "query")):
        original = getattr(ContinuousValidator, name)
        monkeypatch.setattr(ContinuousValidator, name,
                            lambda self, *a, _o=original, _t=tag: events.append(_t) or _o(self, *a))
    rejected, accepted = _against_fine_sampling(continuous, fine, scene.q_init, scene.robot_slice(), 0.1,
                                                np.random.default_rng(4), 120)
    assert rejected >= 3 and accepted >= 3
    # a sampled stretch, then the next piece refreshed from the carried bounds
    assert any(a == "sampled" and b == "refresh" for a, b in zip(events, events[1:]))


def _against_fine_sampling(continuous, fine, q_init, slots: slice, move: float, rng, tries: int) -> tuple[int, int]:
    """``(rejected, accepted)``: random paths of 4 pieces (the ``slots`` of ``q_init``
    moved by up to 0.6, then by up to ``move`` per piece) checked by ``continuous``, which
    must reject each one that the 1 mm sampling ``fine`` rejects."""
    n = len(range(*slots.indices(len(q_init))))
    rejected = accepted = 0
    for _ in range(tries):
        q = q_init.copy()
        q[slots] += rng.uniform(-0.6, 0.6, n)
        path = [q]
        for _ in range(4):
            path.append(path[-1].copy())
            path[-1][slots] += rng.uniform(-move, move, n)
        path = np.array(path)
        if not fine.is_free(path[0]):
            continue
        ok = continuous.is_valid_path(path)
        if not fine.is_valid_path(path):
            rejected += 1
            assert not ok
        accepted += ok
    return rejected, accepted


def test_bounding_sphere_gaps_never_exceed_the_distance_of_a_pair() -> None:
    """The gaps a refresh takes instead of a distance (``_Subset.sphere_gaps``) are lower
    bounds of every active pair's distance, on convex hulls of meshes and on primitives,
    at random configurations of a two-arm scene."""
    from manipulation.planning.validation.segment import ContinuousValidator, with_convex_hulls

    scene = with_convex_hulls(scene_of("dual_arm_carry"))
    validator = ContinuousValidator(scene, 0.005)
    subset, c = validator._subset_data(), validator.checker
    rng, certified = np.random.default_rng(5), 0
    for _ in range(30):
        q, r = scene.q_init.copy(), scene.robot_slice()
        q[r] += rng.uniform(-1.5, 1.5, r.stop)
        for obj in scene.objects.values():  # the bar anywhere near, turned at random
            q[obj.idx_q:obj.idx_q + 3] += rng.uniform(-0.5, 0.5, 3)
            quat = rng.normal(size=4)
            q[obj.idx_q + 3:obj.idx_q + 7] = quat / np.linalg.norm(quat)
        pin.updateGeometryPlacements(c.model, c.data, c.geom, subset.gdata, q)
        gaps = subset.sphere_gaps(validator._a, validator._b, validator._radii)
        exact = np.array([pin.computeDistance(c.geom, subset.gdata, k).min_distance for k in validator._pair_ids])
        assert (gaps <= exact + 1e-9).all()
        certified += int((gaps > 0.0).sum())
    assert certified > 0  # the bound is not vacuous


def test_refreshes_certified_by_bounding_spheres_never_accept_a_colliding_path(monkeypatch) -> None:
    """Paths of two arms (many stale pairs at each refresh, most far apart: the spheres'
    gaps stand in for their distances) are rejected whenever a 1 mm sampling rejects them."""
    from manipulation.planning.validation import segment

    hulls = segment.with_convex_hulls(scene_of("dual_arm_carry"))
    continuous, fine = segment.ContinuousValidator(hulls, 0.005), SegmentValidator(hulls, 0.001)
    certified = []
    original = segment._Subset.sphere_gaps

    def counted(self, a, b, radii):
        gaps = original(self, a, b, radii)
        certified.append(int((gaps > 0.0).sum()))
        return gaps

    monkeypatch.setattr(segment._Subset, "sphere_gaps", counted)
    rejected, accepted = _against_fine_sampling(continuous, fine, hulls.q_init, hulls.robot_slice(), 0.15,
                                                np.random.default_rng(6), 60)
    assert rejected >= 3 and accepted >= 3
    assert sum(certified) > 0

"""The constraints on the bundled ur3-spheres problem's scene (the composite model of
``manipulation.scene``): the states HPP's graph has, projected from random samples."""

from __future__ import annotations

from pathlib import Path

import numpy as np
import pinocchio as pin
import pytest

from manipulation.constraints import (
    ConstraintSet,
    ConvexPolygon,
    ExplicitPlacement,
    ExplicitRelativePose,
    Comparison,
    Implicit,
    Placement,
    ProgressiveProjector,
    grasp,
    pregrasp,
)

scene_mod = pytest.importorskip("manipulation.scene")
spec_mod = pytest.importorskip("manipulation.spec")

PROBLEM = Path(__file__).resolve().parents[2] / "problems" / "ur3_spheres.yaml"


@pytest.fixture(scope="module")
def spheres():
    return scene_mod.build_scene(spec_mod.load_problem(PROBLEM))


def polygon(surface) -> ConvexPolygon:
    return ConvexPolygon(surface.frame_id, surface.vertices, surface.normal, surface.name)


def sample(rng, model) -> np.ndarray:
    q = np.empty(model.nq)
    q[:6] = rng.uniform(model.lowerPositionLimit[:6], model.upperPositionLimit[:6])
    for i in (6, 13):
        q[i : i + 3] = rng.uniform([-0.4, -0.4, 0.0], [0.4, 0.4, 0.4])
        quat = rng.normal(size=4)
        q[i + 3 : i + 7] = quat / np.linalg.norm(quat)
    return q


def placements(sc):
    ground = [polygon(sc.surfaces["ground/top"])]
    return {o: ExplicitPlacement(sc.model, [polygon(sc.surfaces[f"{o}/bottom"])], ground, name=f"place_{o}")
            for o in ("sphere0", "sphere1")}


def test_initial_configuration_projects_onto_free_state(spheres):
    p = placements(spheres)
    free = ConstraintSet(spheres.model, [], list(p.values()), rhs_from_input=[e.name for e in p.values()])
    res = free.project(spheres.q_init)
    assert res.success
    # the spheres rest 2 cm + HPP's 1e-4 margin above the ground, where they were
    for o, i in (("sphere0", 6), ("sphere1", 13)):
        np.testing.assert_allclose(res.q[i : i + 2], spheres.q_init[i : i + 2], atol=1e-12)
        assert res.q[i + 2] == pytest.approx(0.02 + 1e-4, abs=1e-9)
    np.testing.assert_allclose(res.q[:6], spheres.q_init[:6])


def test_symmetric_grasp_state_and_its_leaf(spheres, rng):
    sc, model = spheres, spheres.model
    g, h = sc.grippers["ur3/gripper"], sc.handles["sphere0/handle"]
    assert h.mask == (True, True, True, False, True, True)
    p = placements(sc)
    state = ConstraintSet(model, [Implicit.equal_to_zero(grasp(model, g.frame_id, h.frame_id, mask=h.mask))],
                          [p["sphere1"]], rhs_from_input=["place_sphere1"])
    ok = [state.project(sample(rng, model)) for _ in range(15)]
    assert sum(r.success for r in ok) >= 13
    q0 = next(r.q for r in ok if r.success)
    # transfer leaf: the relative pose (up to the free rotation) kept, the other sphere kept
    comparison = [Comparison.EQUAL_TO_ZERO if m else Comparison.EQUALITY for m in h.mask]
    holds = ExplicitRelativePose(model, g.frame_id, h.frame_id, comparison=comparison, name="holds")
    leaf = ConstraintSet(model, [], [holds, p["sphere1"]]).with_rhs_from(q0)
    q1 = leaf.project(sample(rng, model)).q
    path = ProgressiveProjector(leaf, step=0.05).project(q0, q1)
    assert path.success
    rot = [grasp(model, g.frame_id, h.frame_id).value(q)[3] for q in path.waypoints]
    np.testing.assert_allclose(rot, rot[0], atol=1e-9)
    assert np.abs(path.waypoints[:, 13:] - q0[13:]).max() < 1e-9


def test_pregrasp_waypoint_state(spheres, rng):
    sc, model = spheres, spheres.model
    g, h = sc.grippers["ur3/gripper"], sc.handles["sphere0/handle"]
    clearance = g.clearance + h.clearance
    ground = [polygon(sc.surfaces["ground/top"])]
    place0 = Placement(model, [polygon(sc.surfaces["sphere0/bottom"])], ground, name="place_sphere0")
    p = placements(sc)
    cs = ConstraintSet(
        model,
        [Implicit.equal_to_zero(pregrasp(model, g.frame_id, h.frame_id, clearance, mask=h.mask)),
         Implicit.equal_to_zero(place0)],
        [p["sphere1"]], rhs_from_input=["place_sphere1"])
    data = model.createData()
    done = 0
    for _ in range(20):
        res = cs.project(sample(rng, model))
        if not res.success:
            continue
        done += 1
        pin.framesForwardKinematics(model, data, res.q)
        gripper, handle = data.oMf[g.frame_id], data.oMf[h.frame_id]
        np.testing.assert_allclose(gripper.translation, handle.act(np.array([-clearance, 0, 0])), atol=2e-4)
        assert handle.rotation[2, 0] == pytest.approx(-1.0, abs=1e-4)  # approach from above
        assert np.all(res.q[:6] >= model.lowerPositionLimit[:6]) and np.all(res.q[:6] <= model.upperPositionLimit[:6])
    assert done >= 8  # HPP: 57-60 % on this state

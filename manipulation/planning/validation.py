r"""Collision checking of straight Lie-group segments with a proven bound on the motion
between two checks.

Along :math:`q(s) = q_0 \oplus s\,v`, :math:`v = q_1 \ominus q_0`, :math:`s \in [0, 1]`,
the tangent velocity is constant. A point :math:`p` of a body moves at most

.. math:: \lVert \Delta p \rVert \le \sum_{j \in \mathrm{supp}(p)}
          \lVert v_j^{lin} \rVert + \lVert v_j^{ang} \rVert\, r_j(p)

where :math:`v_j^{lin}, v_j^{ang}` are the translational and rotational parts of joint
:math:`j`'s tangent (a revolute joint has only the latter, a prismatic one only the
former, a free-flyer both: its interpolation is a screw motion, body velocity constant)
and :math:`r_j(p)` bounds the distance of :math:`p` from joint :math:`j`'s origin by the
chain of joint offsets from :math:`j` down to :math:`p`'s body plus the body's bounding
sphere (configuration independent). Cutting the segment into
:math:`n = \lceil B / \delta \rceil` pieces, :math:`B` the bound over every geometry,
moves no body point more than :math:`\delta` (``collision_step``) between two checks.
"""

from __future__ import annotations

import dataclasses
from collections.abc import Callable

import coal
import numpy as np
import pinocchio as pin

from manipulation.scene import CollisionChecker, Scene

_LINEAR = {"JointModelPX", "JointModelPY", "JointModelPZ", "JointModelPrismaticUnaligned"}
_ROTARY = {"JointModelRX", "JointModelRY", "JointModelRZ", "JointModelRevoluteUnaligned",
           "JointModelRUBX", "JointModelRUBY", "JointModelRUBZ", "JointModelRevoluteUnboundedUnaligned"}


def _joint_parts(model: pin.Model) -> list[tuple[np.ndarray, np.ndarray]]:
    """Per joint (index 0 = universe), the tangent columns of its translation and rotation."""
    parts = [(np.zeros(0, int), np.zeros(0, int))]
    for j in model.joints[1:]:
        kind, cols = j.shortname(), np.arange(j.idx_v, j.idx_v + j.nv)
        if kind in _ROTARY:
            parts.append((np.zeros(0, int), cols))
        elif kind in _LINEAR:
            parts.append((cols, np.zeros(0, int)))
        elif kind == "JointModelFreeFlyer":
            parts.append((cols[:3], cols[3:]))
        elif kind == "JointModelSpherical" or kind == "JointModelSphericalZYX":
            parts.append((np.zeros(0, int), cols))
        elif kind == "JointModelPlanar":
            parts.append((cols[:2], cols[2:]))
        else:
            raise ValueError(f"no motion bound for joint {model.names[j.id]} of type {kind}")
    return parts


def _geometry_radii(model: pin.Model, geom: pin.GeometryModel) -> tuple[np.ndarray, np.ndarray]:
    """``(supports, radius)``, both (n_geometries x n_joints): whether joint j moves
    geometry g, and the bound on the distance of g's points from j's origin."""
    n = len(geom.geometryObjects)
    supports = np.zeros((n, model.njoints), dtype=bool)
    radius = np.zeros((n, model.njoints))
    offset = np.array([np.linalg.norm(model.jointPlacements[j].translation) for j in range(model.njoints)])
    for g, go in enumerate(geom.geometryObjects):
        go.geometry.computeLocalAABB()
        centre = go.placement.act(np.asarray(go.geometry.aabb_center))
        reach = float(np.linalg.norm(centre) + go.geometry.aabb_radius)
        j = go.parentJoint
        while j > 0:
            supports[g, j] = True
            radius[g, j] = reach
            reach += offset[j]
            j = model.parents[j]
    return supports, radius


def with_convex_hulls(scene: Scene) -> Scene:
    """``scene`` with every mesh replaced by its convex hull, for the planner's checks: a
    hull contains its mesh, so what is collision-free with hulls is collision-free with
    the meshes (the converse fails only near concave parts), and a hull query costs a
    fraction of a mesh one (GJK instead of triangle pairs)."""
    geom = scene.geom.copy()
    for go in geom.geometryObjects:
        if isinstance(go.geometry, coal.BVHModelBase) and go.geometry.num_vertices > 3:
            go.geometry.buildConvexHull(True, "Qt")
            go.geometry = go.geometry.convex
    return dataclasses.replace(scene, geom=geom)


class MotionBound:
    """The bound :math:`B(q_0, q_1)` of the module docstring, precomputed per geometry."""

    def __init__(self, model: pin.Model, geom: pin.GeometryModel) -> None:
        self.model = model
        self._parts = _joint_parts(model)
        supports, self._radius = _geometry_radii(model, geom)
        self._supports = supports.astype(float)
        moving = supports.any(axis=1)
        self._supports, self._radius = self._supports[moving], self._radius[moving]

    def of_tangent(self, v: np.ndarray) -> float:
        lin = np.array([np.linalg.norm(v[a]) if len(a) else 0.0 for a, _ in self._parts])
        ang = np.array([np.linalg.norm(v[b]) if len(b) else 0.0 for _, b in self._parts])
        if not len(self._radius):
            return 0.0
        return float(np.max(self._supports @ lin + self._radius @ ang))

    def __call__(self, q0: np.ndarray, q1: np.ndarray) -> float:
        return self.of_tangent(pin.difference(self.model, q0, q1))


class SegmentValidator:
    """Collision checks of configurations and of straight segments between them.

    ``step`` is the largest motion of any body point between two checks (m). A validity
    predicate on configurations can be added (e.g. a leaf's residual)."""

    def __init__(self, scene: Scene, step: float, checker: CollisionChecker | None = None) -> None:
        self.scene = scene
        self.model = scene.model
        self.step = float(step)
        self.checker = checker or CollisionChecker(scene)
        self.static_contacts = self._skip_static_pairs()
        self.bound = MotionBound(scene.model, scene.geom)
        self.checks = 0

    def _skip_static_pairs(self) -> list[str]:
        """Switch off the pairs of two geometries that never move (a robot's fixed base on
        the table): their answer is the same at every configuration, so it is computed
        once; the pairs found in collision are returned (the problem is then infeasible).
        Every other pair of the checker is switched on."""
        geom = self.scene.geom
        static = [geom.geometryObjects[p.first].parentJoint == 0 and geom.geometryObjects[p.second].parentJoint == 0
                  for p in geom.collisionPairs]
        touching = [str(c) for c in self.checker.contacts(self.scene.q_init)
                    if static[_pair_index(geom, c.geometry_a, c.geometry_b)]]
        self.checker.set_active_pairs(~np.array(static, dtype=bool))
        return touching

    def is_free(self, q: np.ndarray) -> bool:
        self.checks += 1
        return self.checker.is_collision_free(q)

    def intervals(self, q0: np.ndarray, q1: np.ndarray) -> int:
        """Number of pieces the segment is cut into so that each moves points at most ``step``."""
        return max(1, int(np.ceil(self.bound(q0, q1) / self.step)))

    def first_invalid(self, q0: np.ndarray, q1: np.ndarray,
                      extra: Callable[[np.ndarray], bool] | None = None) -> float | None:
        """Parameter of the first invalid sample along ``q0 -> q1`` after the start
        (``None`` when every sample is valid): the valid prefix an extension keeps."""
        n = self.intervals(q0, q1)
        for k in range(1, n + 1):
            q = pin.interpolate(self.model, q0, q1, k / n)
            if not self.is_free(q) or (extra is not None and not extra(q)):
                return k / n
        return None

    def is_valid_segment(self, q0: np.ndarray, q1: np.ndarray) -> bool:
        """Every sample after the start collision-free. Samples are visited coarse to fine
        (bisection order): a colliding segment is rejected sooner on average."""
        n = self.intervals(q0, q1)
        for k in _bisection_order(n):
            if k and not self.is_free(pin.interpolate(self.model, q0, q1, k / n)):
                return False
        return True

    def is_valid_path(self, waypoints: np.ndarray) -> bool:
        """Every sample of the piecewise geodesic path collision-free (start included)."""
        if not self.is_free(waypoints[0]):
            return False
        return all(self.is_valid_segment(a, b) for a, b in zip(waypoints[:-1], waypoints[1:]))


def _bisection_order(n: int) -> list[int]:
    """0..n, endpoints first, then midpoints of ever finer halves."""
    out, seen = [], set()
    for k in (n, 0):
        out.append(k)
        seen.add(k)
    intervals = [(0, n)]
    while intervals:
        nxt = []
        for a, b in intervals:
            if b - a < 2:
                continue
            m = (a + b) // 2
            if m not in seen:
                seen.add(m)
                out.append(m)
            nxt += [(a, m), (m, b)]
        intervals = nxt
    return out



def _pair_index(geom: pin.GeometryModel, a: str, b: str) -> int:
    ia, ib = geom.getGeometryId(a), geom.getGeometryId(b)
    return geom.findCollisionPair(pin.CollisionPair(min(ia, ib), max(ia, ib)))

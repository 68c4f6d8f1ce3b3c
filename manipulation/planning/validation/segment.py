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

**Security margins.** :meth:`SegmentValidator.with_margin` gives a view that keeps pair
:math:`k` at least :math:`m_k` apart (``planner.security_margin`` on transit and transfer
motions, ``clearance.py``): a configuration is free when :math:`d_k \ge m_k` for every
pair (coal's security margin on the collision request), and a segment is valid when
:math:`d_k(s) \ge m_k` at *every* :math:`s`, not only at the samples:

- where a distance certifies the step (:class:`ContinuousValidator`), :math:`d_k(s') \ge
  d_k(s) - c_k |s' - s|` (:class:`PairBound`), so the step :math:`(d_k - m_k) / c_k`
  keeps :math:`d_k - m_k \ge 0` on it;
- where samples are checked (:class:`SegmentValidator`, and the stretches close to
  contact of :class:`ContinuousValidator`), two consecutive samples move no body point
  more than :math:`\delta`, so any point of the segment is within :math:`\delta / 2` of
  a sample for each of the two bodies of a pair, and their distance differs from the
  sample's by at most :math:`\delta`: a sample is accepted when :math:`d_k \ge m_k +
  \delta`, which keeps :math:`d_k - m_k \ge 0` between samples (the start of a
  segment is such a sample too, unless a distance certifies the stretch next to it).
  With :math:`m_k > 0` the sampled check is therefore a proof of a collision-free
  segment, not only a resolution.

A pair with :math:`m_k = 0` is checked as before (:math:`d_k > 0` at the samples).
"""

from __future__ import annotations

import copy
import dataclasses
import functools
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
        reach = _own_reach(go)
        j = go.parentJoint
        while j > 0:
            supports[g, j] = True
            radius[g, j] = reach
            reach += offset[j]
            j = model.parents[j]
    return supports, radius


def _own_reach(go: pin.GeometryObject) -> float:
    """Bound on the distance of the points of ``go`` from its joint's origin."""
    go.geometry.computeLocalAABB()
    return float(np.linalg.norm(go.placement.act(np.asarray(go.geometry.aabb_center))) + go.geometry.aabb_radius)


def _ancestors(model: pin.Model, j: int) -> list[int]:
    """``[j, parent of j, ..., 0]``."""
    out = [j]
    while j > 0:
        j = model.parents[j]
        out.append(j)
    return out


def rigid_clusters(joints: list[tuple[int, int]]) -> list[frozenset[int]]:
    """The groups of joints that ``joints`` (pairs whose bodies keep their relative pose)
    bind together, transitively (a held object and both grippers holding it)."""
    root: dict[int, int] = {}

    def find(j: int) -> int:
        while root.setdefault(j, j) != j:
            j = root[j]
        return j

    for a, b in joints:
        root[find(a)] = find(b)
    groups: dict[int, set[int]] = {}
    for j in list(root):
        groups.setdefault(find(j), set()).add(j)
    return [frozenset(g) for g in groups.values()]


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
        parts = _joint_parts(model)
        # per joint, which tangent columns make its translation and its rotation: the
        # norms of those groups are sqrt(G v^2)
        self._lin = np.zeros((model.njoints, model.nv))
        self._ang = np.zeros((model.njoints, model.nv))
        for j, (a, b) in enumerate(parts):
            self._lin[j, a] = 1.0
            self._ang[j, b] = 1.0
        supports, radius = _geometry_radii(model, geom)
        self._supports, self._radius = supports.astype(float), radius
        self._offset = np.array([np.linalg.norm(model.jointPlacements[j].translation) for j in range(model.njoints)])
        self._rotary = np.array([j == 0 or model.joints[j].shortname() in _ROTARY for j in range(model.njoints)])
        self._reach = np.array([_own_reach(go) for go in geom.geometryObjects])
        self._joint_of = np.array([go.parentJoint for go in geom.geometryObjects], dtype=int)

    def joint_speeds(self, v: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """Per joint, the norms of the translational and rotational parts of ``v``."""
        v2 = v * v
        return np.sqrt(self._lin @ v2), np.sqrt(self._ang @ v2)

    def per_geometry(self, v: np.ndarray) -> np.ndarray:
        """The bound for each geometry (0 for the fixed ones)."""
        return self.of_speeds(*self.joint_speeds(v))

    def of_speeds(self, lin: np.ndarray, ang: np.ndarray) -> np.ndarray:
        """:meth:`per_geometry` from :meth:`joint_speeds`."""
        return self._supports @ lin + self._radius @ ang

    def relative(self, a: np.ndarray, b: np.ndarray) -> "PairBound":
        """The bound on how much the distance of geometries ``a[k]`` and ``b[k]`` changes."""
        sa, sb = self._supports[a].astype(bool), self._supports[b].astype(bool)
        only_a, only_b = sa & ~sb, sb & ~sa
        return PairBound(self, (only_a | only_b).astype(float), self._radius[a] * only_a + self._radius[b] * only_b)

    def of_tangent(self, v: np.ndarray) -> float:
        return float(np.max(self.per_geometry(v), initial=0.0))

    def about(self, g: int, c: int) -> tuple[np.ndarray, np.ndarray] | None:
        r"""``(lin, ang)`` over the joints: how much geometry ``g`` moves relative to the
        body of joint ``c``, :math:`\sum_j \lVert v_j^{lin} \rVert\, lin_j + \lVert
        v_j^{ang} \rVert\, ang_j`, through the tree path between them: the joints above
        ``g`` up to their common ancestor turn it with its radius, and those above ``c`` up
        to it turn it (``c`` held still) about their origins, at most the chain of joint
        offsets from ``g``'s joint away (plus ``g``'s bounding sphere). ``None`` when a
        joint of that second kind is not revolute (a sliding one changes the chain's
        length)."""
        model, jg = self.model, int(self._joint_of[g])
        above_g, above_c = _ancestors(model, jg), _ancestors(model, c)
        common = next(j for j in above_g if j in set(above_c))
        up, down = above_g[:above_g.index(common)], above_c[:above_c.index(common)]
        if not self._rotary[down].all():
            return None
        lin, ang = np.zeros(model.njoints), np.zeros(model.njoints)
        lin[up] = self._supports[g, up]
        ang[up] = self._radius[g, up]
        lever = self._reach[g] + float(self._offset[up].sum())
        for j in reversed(down):  # from the common ancestor down to c
            lever += self._offset[j]
            ang[j] = lever
        return lin, ang

    def __call__(self, q0: np.ndarray, q1: np.ndarray) -> float:
        return self.of_tangent(pin.difference(self.model, q0, q1))


@dataclasses.dataclass(frozen=True)
class PairBound:
    r"""Per collision pair :math:`(a, b)`, the bound on the change of their distance along a
    segment: the distance depends only on the pose of :math:`b` relative to :math:`a`,
    which the joints supporting both (their common ancestors) leave unchanged, so

    .. math:: c_{ab} = \sum_{j \in \mathrm{supp}(a) \,\triangle\, \mathrm{supp}(b)}
              \lVert v_j^{lin} \rVert + \lVert v_j^{ang} \rVert\, r_j

    with :math:`r_j` the radius of whichever of the two geometries :math:`j` moves; a link
    against a link of the same arm gains the joints above both."""

    bound: MotionBound
    lin: np.ndarray
    ang: np.ndarray

    def __call__(self, v: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """``(per pair, per geometry)`` bounds along tangent ``v``."""
        return self.of_speeds(*self.bound.joint_speeds(v))

    def of_speeds(self, lin: np.ndarray, ang: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """:meth:`__call__` from ``MotionBound.joint_speeds``."""
        return self.lin @ lin + self.ang @ ang, self.bound.of_speeds(lin, ang)


RIGID_DRIFT = 1e-4
"""Bound (m) on how much a held object moves relative to its gripper along one chord of a
lifted path: the chord deviates from the leaf by at most 2.5e-5 at its midpoint
(``leaf.ReducedLeaf``), with a margin for rotation times the object's size."""


class SegmentValidator:
    """Collision checks of configurations and of straight segments between them.

    ``step`` is the largest motion of any body point between two checks (m). A validity
    predicate on configurations can be added (e.g. a leaf's residual). ``margins``: the
    distance each collision pair keeps (zero here, see :meth:`with_margin`);
    :attr:`checker` answers for configurations, :attr:`sampler` for the samples of a
    segment (the margins plus ``step``, module docstring)."""

    def __init__(self, scene: Scene, step: float, checker: CollisionChecker | None = None) -> None:
        self.scene = scene
        self.model = scene.model
        self.step = float(step)
        self.checker = checker or CollisionChecker(scene)
        self.static_contacts = self._skip_static_pairs()
        self.bound = MotionBound(scene.model, scene.geom)
        self.margins = np.zeros(len(scene.geom.collisionPairs))
        self.sampler = self.checker
        self._views: dict[bytes, SegmentValidator] = {}  # shared with the views
        self.checks = 0
        self.rigid_drift = RIGID_DRIFT  # see ContinuousValidator (sampling needs no hint)

    def with_margin(self, margins: np.ndarray) -> "SegmentValidator":
        """A view of this validator that keeps collision pair ``k`` at least ``margins[k]``
        apart (module docstring); ``self`` when every margin is zero. The view has its own
        collision data (the margins live on the collision requests) and shares the rest."""
        margins = np.asarray(margins, dtype=float)
        if margins.shape != self.margins.shape or ((margins < 0) & np.isfinite(margins)).any():
            raise ValueError(f"margins must be {self.margins.size} non-negative distances (or -inf: not checked), one per collision pair")
        if not (margins > 0).any() and np.isfinite(margins).all():
            return self
        key = margins.tobytes()
        if key not in self._views:  # the transitions of one state share their margins
            view = copy.copy(self)
            view.margins = margins
            view.checker = _checker_with_margins(self.checker, margins)
            view.sampler = _checker_with_margins(self.checker, np.where(margins > 0, margins + self.step, np.minimum(margins, 0.0)))
            self._views[key] = view
        return self._views[key]

    def with_rigid_drift(self, drift: float) -> "SegmentValidator":
        """A view of this validator whose ``rigid`` pairs close by at most ``drift`` (m)
        along one piece, for paths whose chords deviate from their leaf by more than a
        lifted path's (a closed chain's refined chords: ``closed_chain.rigid_drift``)."""
        if drift == self.rigid_drift:
            return self
        view = copy.copy(self)
        view.rigid_drift = float(drift)
        return view

    def rigid_reach(self, rigid: frozenset[int]) -> float:
        """The largest distance of a point of a geometry of the ``rigid`` pairs from its
        own joint's origin, both geometries of a pair summed (the lever arm by which a
        relative rotation of the two bodies moves their closest points)."""
        geom, radius = self.scene.geom, self.bound._radius
        reach = 0.0
        for k in rigid:
            p = geom.collisionPairs[k]
            reach = max(reach, sum(float(radius[g, geom.geometryObjects[g].parentJoint]) for g in (p.first, p.second)))
        return reach

    def closest_pair(self, q: np.ndarray) -> tuple[str, float] | None:
        """The pair of geometries closest to its margin at ``q`` among those that violate it
        (named ``a <-> b``) and their distance, or ``None`` when ``q`` keeps every margin."""
        c = self.checker
        if c.is_collision_free(q):
            return None
        pin.computeDistances(c.model, c.data, c.geom, c.gdata, q)
        active = np.asarray(c.gdata.activeCollisionPairs, dtype=bool)
        d = np.array([r.min_distance for r in c.gdata.distanceResults])
        short = np.where(active, d - self.margins, np.inf)
        k = int(np.argmin(short))
        p = c.geom.collisionPairs[k]
        return f"{c.geom.geometryObjects[p.first].name} <-> {c.geom.geometryObjects[p.second].name}", float(d[k])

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
        """``q`` collision-free, every pair at least its margin apart."""
        self.checks += 1
        return self.checker.is_collision_free(q)

    def _sample_free(self, q: np.ndarray) -> bool:
        """A sample of a segment free, with the margins that cover the motion to the next
        (module docstring)."""
        self.checks += 1
        return self.sampler.is_collision_free(q)

    def intervals(self, q0: np.ndarray, q1: np.ndarray) -> int:
        """Number of pieces the segment is cut into so that each moves points at most ``step``."""
        return max(1, int(np.ceil(self.bound(q0, q1) / self.step)))

    def first_invalid(self, q0: np.ndarray, q1: np.ndarray,
                      extra: Callable[[np.ndarray], bool] | None = None) -> float | None:
        """Parameter of the first invalid sample along ``q0 -> q1`` after the start
        (``None`` when every sample is valid): the valid prefix an extension keeps."""
        n = self.intervals(q0, q1)
        if self.margins.any() and not self._sample_free(q0):
            return 0.0  # the start is too close for the motion next to it (module docstring)
        for k in range(1, n + 1):
            q = pin.interpolate(self.model, q0, q1, k / n)
            if not self._sample_free(q) or (extra is not None and not extra(q)):
                return k / n
        return None

    def valid_prefix(self, waypoints: np.ndarray, rigid: frozenset[int] = frozenset()) -> int:
        """How many leading pieces of the path are valid (``len(waypoints) - 1``: all of
        them), each checked as ``is_valid_path(..., check_start=False)`` checks it: the
        valid prefix an extension keeps."""
        waypoints = np.asarray(waypoints)
        for k, (a, b) in enumerate(zip(waypoints[:-1], waypoints[1:])):
            if not self.is_valid_path(np.array([a, b]), check_start=False, rigid=rigid):
                return k
        return len(waypoints) - 1

    def is_valid_segment(self, q0: np.ndarray, q1: np.ndarray) -> bool:
        """Every sample after the start collision-free."""
        return self.is_valid_path(np.array([q0, q1]), check_start=False)

    def is_valid_path(self, waypoints: np.ndarray, check_start: bool = True, rigid: frozenset[int] = frozenset()) -> bool:
        """Every sample of the piecewise geodesic path collision-free (``rigid`` is for
        :class:`ContinuousValidator`; sampling needs no hint). The samples of all
        pieces are visited coarse to fine (bisection order over the whole path), so that
        an invalid path is rejected after few checks on average."""
        waypoints = np.asarray(waypoints)
        # with margins the start is a sample like the others: its neighbourhood relies on it
        if (check_start or self.margins.any()) and not self._sample_free(waypoints[0]):
            return False
        counts = [self.intervals(a, b) for a, b in zip(waypoints[:-1], waypoints[1:])]
        ends = np.cumsum(counts)
        for g in _bisection_order(int(ends[-1])) if len(counts) else ():
            if g == 0:
                continue
            i = int(np.searchsorted(ends, g))  # piece holding global sample g (its end when g == ends[i])
            k = g - (ends[i - 1] if i else 0)
            if not self._sample_free(pin.interpolate(self.model, waypoints[i], waypoints[i + 1], k / counts[i])):
                return False
        return True


_min, _max = np.minimum.reduce, np.maximum.reduce

QUICK_SAMPLES = 3
"""Configurations of a path checked before its pieces (``ContinuousValidator._quick_reject``)."""

DISTANCE_PAYS = 4.0
"""A distance query costs about 3.4 collision checks on convex hulls: worth it when it
certifies at least this many discrete steps."""

SUBSET_PAYS = 8
"""A sample checks only the pairs close to contact when they are fewer than the active
pairs over this factor (a pair checked alone from Python costs several of a batched
check's)."""

MEASURED_KEPT = 512
"""Configurations whose measured distances a :class:`ContinuousValidator` keeps
(``_distances``): a search extends from the same node again and again, and each
extension starts with the distances at that node."""


class ContinuousValidator(SegmentValidator):
    r"""Segments checked with distances, as HPP's continuous validation: at a sample where
    pair :math:`k` is :math:`d_k` apart, neither of its geometries can close that gap
    before :math:`\Delta s = \min_k d_k / c_k`, :math:`c_k` the bound of
    :class:`PairBound` over the piece (the motions of the two geometries, less those of
    the joints above both); the next sample is
    that far, and the distances left at the piece's end carry over to the next piece.
    Between two samples every distance is carried as a lower bound,
    :math:`d_k - c_k \Delta s`: at the next sample only the pairs whose bound no longer
    certifies the rest of the piece are measured again (one by one, or all in one batched
    query where more than half of them are), the others keep their bounds; a pair whose
    bounding spheres are far enough apart to certify the rest of the piece takes their
    gap instead (:meth:`_refresh`), which gives the same steps for no narrow-phase query.
    Where that is less than a few discrete steps (close to contact), the rest of the
    piece is checked as :class:`SegmentValidator` does (no body point moving more than
    :attr:`step` between two checks), which costs less there; the pairs whose bounds
    certified the rest carry them to the next piece, the close ones a bound of 0 (free at
    the piece's end, which was sampled), so that the next piece measures those alone.

    ``rigid`` pairs (a held object and its gripper's link) keep their relative pose on
    the leaf: along a chord between two lifted samples they drift by the chord's
    deviation only, so their :math:`c_k` is :data:`RIGID_DRIFT` instead of the sum of
    their motions. When twice that drift is within :attr:`step`, a rigid pair without
    margin is checked as the sampled check would check it (its relative motion between
    any two points of the path is within the step), at the distances measured anyway,
    and never makes the piece fall back to samples: a hand holds a placard 0.6 mm from
    its wrist, which a bound of 1.5 mm per chord would otherwise never certify, and the
    samples check every pair of the robot. Distances on convex hulls are cheap (GJK); use it with
    :func:`with_convex_hulls`."""

    def __init__(self, scene: Scene, step: float, checker: CollisionChecker | None = None) -> None:
        super().__init__(scene, step, checker)
        geom = scene.geom
        active = [k for k, p in enumerate(geom.collisionPairs) if self.checker.gdata.activeCollisionPairs[k]]
        self._pairs = np.array(active, dtype=int)
        self._pair_ids = [int(k) for k in active]
        self._a = np.array([geom.collisionPairs[k].first for k in active], dtype=int)
        self._b = np.array([geom.collisionPairs[k].second for k in active], dtype=int)
        self._results = [self.checker.gdata.distanceResults[k] for k in active]
        self._closing = self.bound.relative(self._a, self._b)
        # both bounds of a piece from the joints' speeds in two matrix products, not
        # six (_piece_free's per-call overhead): speeds = sqrt(rows @ v^2), then
        # [closing per pair; motion per geometry] = map @ speeds
        b = self.bound
        self._speed_rows = np.vstack((b._lin, b._ang))
        self._speed_map = np.vstack((np.hstack((self._closing.lin, self._closing.ang)), np.hstack((b._supports, b._radius))))
        self._position = {k: i for i, k in enumerate(active)}
        self._margin = np.zeros(len(active))  # per active pair
        self.distance_queries = 0
        self.pair_distances = 0  # pairs measured, all queries together
        self._held: dict[frozenset[int], np.ndarray] = {}  # rigid pairs -> their positions
        self._clusters: dict[frozenset[int], list[tuple[np.ndarray, np.ndarray, int]]] = {}  # rigid pairs -> bounds
        self._off = np.zeros(0, dtype=int)  # active pairs a view switched off (positions)
        # q's bytes -> the distances at q and which of them are spheres' gaps (None: none)
        self._measured: dict[bytes, tuple[np.ndarray, np.ndarray | None]] = {}
        # _subset_data, per checker (id): shared with every view, the rigid-drift ones
        # included (a copy per leaf motion, each of which would build its own otherwise)
        self._subsets: dict[int, _Subset] = {}
        self._centres, radii = _bounding_spheres(geom)
        self._radii = radii[self._a] + radii[self._b]  # per active pair, both spheres

    def with_margin(self, margins: np.ndarray) -> SegmentValidator:
        view = super().with_margin(margins)
        if view is not self and view._margin is self._margin:  # a new view: its own distance results
            assert isinstance(view, ContinuousValidator)
            view._results = [view.checker.gdata.distanceResults[int(k)] for k in self._pairs]
            margin = view.margins[self._pairs]
            # a pair switched off (margin -inf) is never measured: infinitely far
            view._off = np.flatnonzero(~np.isfinite(margin))
            view._margin = np.where(np.isfinite(margin), margin, 0.0)
            view._measured = {}  # its own pairs switched off
        return view

    def _distances(self, q: np.ndarray, need: np.ndarray | None = None) -> np.ndarray:
        """The distances of the active pairs at ``q`` (a new array: callers lower and
        refresh it in place). ``need`` (per active pair): a distance that certifies what
        the caller asks of the pair; one whose bounding spheres are more than that apart
        may get their gap instead (a lower bound, as in :meth:`_refresh`). Those of a
        configuration measured before are kept (:data:`MEASURED_KEPT`) and not queried
        again, with which of them are gaps: a gap short of a later ``need`` (or any gap,
        without one) is measured then, and kept."""
        key = q.tobytes()
        entry = self._measured.get(key)
        if entry is None:
            entry = self._query(q) if need is None else self._sphered_query(q, need)
            if len(self._measured) >= MEASURED_KEPT:
                self._measured.clear()
            self._measured[key] = entry
        d, gaps = entry
        if gaps is not None:
            short = np.flatnonzero(gaps if need is None else gaps & ~(d > need))
            if short.size:  # the cached arrays themselves: the measures are kept
                d[short] = self._measure(q, short)
                gaps[short] = False
        return d.copy()

    def _query(self, q: np.ndarray) -> tuple[np.ndarray, None]:
        """Every active pair measured at ``q`` (no gap)."""
        self.distance_queries += 1
        self.pair_distances += len(self._results)
        c = self.checker
        pin.computeDistances(c.model, c.data, c.geom, c.gdata, q)
        d = np.array([r.min_distance for r in self._results])
        if self._off.size:
            d[self._off] = np.inf
        return d, None

    def _sphered_query(self, q: np.ndarray, need: np.ndarray) -> tuple[np.ndarray, np.ndarray | None]:
        """``(distances, gaps)`` at ``q``: the gap of the bounding spheres for the pairs
        where it exceeds ``need`` (``gaps`` marks them), the distance for the others; every
        pair measured (:meth:`_query`) where more than half of them fall short."""
        c, sub = self.checker, self._subset_data()
        pin.updateGeometryPlacements(c.model, c.data, c.geom, sub.gdata, q)
        d = sub.sphere_gaps(self._a, self._b, self._radii)
        gaps = d > need
        if self._off.size:  # never measured: infinitely far (a distance, not a gap)
            gaps[self._off] = True
            near = np.flatnonzero(~gaps)
            d[self._off], gaps[self._off] = np.inf, False
        else:
            near = np.flatnonzero(~gaps)
        if 2 * near.size > d.size:
            return self._query(q)
        self.distance_queries += 1
        if near.size:
            d[near] = self._measure(q, near, placed=True)
        return d, gaps

    def _refresh(self, q: np.ndarray, d: np.ndarray, stale: np.ndarray, closing: np.ndarray, rest: float) -> np.ndarray:
        """``d`` with the distances of the pairs ``stale`` (indices into the active pairs)
        measured at ``q``, the other entries kept. ``closing`` (per active pair) times
        ``rest`` (what is left of the piece) plus the margin certifies the rest of the
        piece; a pair whose bounding spheres are more than that apart gets their gap
        instead of its distance (a lower bound: the same steps as its distance would
        give, the rest of the piece) and costs no narrow-phase query. The others are
        measured, all the active pairs at once where that is cheaper (more than half of
        them)."""
        if 2 * stale.size > d.size:
            return self._distances(q, self._margin + closing * rest)
        c, sub = self.checker, self._subset_data()
        pin.updateGeometryPlacements(c.model, c.data, c.geom, sub.gdata, q)
        near = stale
        if stale.size >= SPHERES_PAY:
            gap = sub.sphere_gaps(self._a.take(stale), self._b.take(stale), self._radii.take(stale))
            far = gap > self._margin.take(stale) + closing.take(stale) * rest
            d[stale[far]] = gap[far]
            near = stale[~far]
        self.distance_queries += 1
        self.pair_distances += near.size
        if near.size:
            d[near] = sub.distances(c.geom, near, self._a, self._b)
        return d

    def _measure(self, q: np.ndarray, pairs: np.ndarray, placed: bool = False) -> list[float]:
        """The distances of ``pairs`` (positions among the active pairs) at ``q``, on the
        subset data (``placed``: its placements are at ``q`` already)."""
        c, sub = self.checker, self._subset_data()
        if not placed:
            pin.updateGeometryPlacements(c.model, c.data, c.geom, sub.gdata, q)
        self.pair_distances += pairs.size
        return sub.distances(c.geom, pairs, self._a, self._b)

    def _subset_data(self) -> "_Subset":
        """A second ``GeometryData`` of the checker's geometry for :meth:`_refresh`, made on
        first use per checker (a margin view has its own) and kept by every view of the
        validator that shares that checker."""
        subset = self._subsets.get(id(self.checker))
        if subset is None:
            # the checker is kept with it: its id stays its own while the entry lives
            subset = self._subsets[id(self.checker)] = _Subset(self.checker, self._pair_ids, self._centres)
        return subset

    def is_valid_path(self, waypoints: np.ndarray, check_start: bool = True, rigid: frozenset[int] = frozenset()) -> bool:
        """As :meth:`SegmentValidator.is_valid_path`; the distances left at the end of a
        piece (lower bounds) carry over to the next, so that a dense path far from
        obstacles costs few queries. With margins, pair :math:`k` is certified for the
        step :math:`(d_k - m_k) / c_k` (module docstring)."""
        waypoints = np.asarray(waypoints)
        if check_start and not self.is_free(waypoints[0]):
            return False
        if self._quick_reject(waypoints):
            return False
        return self.valid_prefix(waypoints, rigid) == len(waypoints) - 1

    def _quick_reject(self, waypoints: np.ndarray) -> bool:
        """Whether one of :data:`QUICK_SAMPLES` configurations in the middle of the path
        (its middle waypoint, then the quarters; the midpoint of a single piece) is closer
        than its margins: the path is then invalid whatever the distances say, found for a
        few collision checks where the pieces before it would have cost queries (the
        connections a planner tries fail more often than not)."""
        n = len(waypoints)
        if n < 2:
            return False
        if n == 2:
            samples = [pin.interpolate(self.model, waypoints[0], waypoints[1], 0.5)]
        else:
            samples = [waypoints[k] for k in _bisection_order(n - 1)[2:2 + QUICK_SAMPLES]]
        return not all(self.is_free(q) for q in samples)

    def valid_prefix(self, waypoints: np.ndarray, rigid: frozenset[int] = frozenset()) -> int:
        """As :meth:`SegmentValidator.valid_prefix`, the distances left at the end of a
        piece carried over to the next (one query certifies many short pieces)."""
        waypoints = np.asarray(waypoints)
        carried = None
        held, clusters = self.prepare(rigid)
        for k, (a, b) in enumerate(zip(waypoints[:-1], waypoints[1:])):
            ok, carried = self._piece_free(a, b, carried, held, clusters)
            if not ok:
                return k
        return len(waypoints) - 1

    def prepare(self, rigid: frozenset[int]) -> tuple[np.ndarray, list[tuple[np.ndarray, np.ndarray, int]]]:
        """The positions of the ``rigid`` pairs among the active ones and their groups'
        bounds (:meth:`_cluster_bounds`), computed on the first call for that set (with
        the second collision data its refreshes measure on, :meth:`_subset_data`)."""
        self._subset_data()
        held = self._held.get(rigid)
        if held is None:
            held = self._held[rigid] = np.array([self._position[k] for k in rigid if k in self._position], dtype=int)
        clusters = self._clusters.get(rigid)
        if clusters is None:
            clusters = self._clusters[rigid] = self._cluster_bounds(rigid)
        return held, clusters

    def _cluster_bounds(self, rigid: frozenset[int]) -> list[tuple[np.ndarray, np.ndarray, int]]:
        r"""Per group of bodies that the ``rigid`` pairs bind together (``rigid_clusters``):
        ``(rows, off, links)``, the rows of a bound on how much each active pair closes,
        :math:`lin\, v^{lin} + ang\, v^{ang} + off` (``rows``: :math:`[lin\; ang]`, against
        the speeds of ``_speed_rows``) plus ``links`` times :attr:`rigid_drift`
        (the group's joints less one: two of them may be bound through the others): each geometry
        moves relative to the group's joint nearest it in the tree
        (:meth:`MotionBound.about`), and the group's bodies keep their relative pose but for
        the drift. On a closed chain the links of two arms holding one object close by
        their wrists' motions only, not by both arms' (``off`` is infinite where a
        geometry has no such bound)."""
        geom, bound = self.scene.geom, self.bound
        joints = [(geom.geometryObjects[geom.collisionPairs[k].first].parentJoint,
                   geom.geometryObjects[geom.collisionPairs[k].second].parentJoint) for k in rigid]
        out = []
        for cluster in rigid_clusters(joints):
            rows = {}
            for g in set(self._a.tolist()) | set(self._b.tolist()):
                about = [b for c in sorted(cluster) if (b := bound.about(g, c)) is not None]
                rows[g] = min(about, key=lambda b: float(b[0].sum() + b[1].sum())) if about else None
            zero = np.zeros(self.model.njoints)
            lin = np.array([(rows[a] or (zero,))[0] + (rows[b] or (zero,))[0] for a, b in zip(self._a, self._b)])
            ang = np.array([(rows[a] or (zero, zero))[1] + (rows[b] or (zero, zero))[1] for a, b in zip(self._a, self._b)])
            off = np.array([0.0 if rows[a] is not None and rows[b] is not None else np.inf for a, b in zip(self._a, self._b)])
            # two of the group's joints may be bound through the others: a drift per link
            out.append((np.hstack((lin, ang)), off, len(cluster) - 1))
        return out

    def _piece_free(self, q0: np.ndarray, q1: np.ndarray, carried: np.ndarray | None,
                    held: np.ndarray, clusters: list[tuple[np.ndarray, np.ndarray, int]] = ()) -> tuple[bool, np.ndarray | None]:
        """``(free, distances left at q1)``; ``carried``: lower bounds of the distances at
        ``q0``; ``clusters``: :meth:`_cluster_bounds`."""
        v = pin.difference(self.model, q0, q1)
        speeds = np.sqrt(self._speed_rows @ (v * v))
        both = self._speed_map @ speeds
        closing, per_geometry = both[:len(self._pair_ids)], both[len(self._pair_ids):]
        if held.size:
            closing[held] = np.minimum(closing[held], self.rigid_drift)
            if 2.0 * self.rigid_drift <= self.step:
                # resolved by construction: a rigid pair without margin moves relative to
                # itself by at most twice the drift between any two points of the path,
                # within the step a sampled check allows between two samples
                closing[held[self._margin[held] == 0.0]] = 0.0
        if clusters:
            for cl_speeds, off, links in clusters:
                closing = np.minimum(closing, cl_speeds @ speeds + off + links * self.rigid_drift)
        # ufunc reductions: the ndarray methods add ~1 us of Python each, in the inner loop
        total = float(_max(per_geometry, initial=0.0))
        if total <= 0.0:
            return True, carried
        discrete = self.step / total
        moving = np.flatnonzero(closing > 0)
        # the loop runs once per distance query: what does not change is taken out of it
        closing_moving = closing[moving] if moving.size else None
        margin, margin_moving = self._margin, self._margin[moving]
        # d: lower bounds of the distances at s, exact where ``fresh``; a pair whose bound
        # already certifies the rest of the piece is not measured again
        s, d, fresh = 0.0, carried, False
        while True:
            if d is None:
                # the pairs whose spheres certify the piece need no narrow phase
                d = self._distances(q0 if s == 0.0 else pin.interpolate(self.model, q0, q1, s), margin + closing * (1.0 - s))
                fresh = True
                if _min(d, initial=np.inf) <= 0.0 or _min(d - margin, initial=np.inf) < 0.0:
                    return False, None
            if closing_moving is None:
                return True, d
            steps = (d[moving] - margin_moving) / closing_moving
            certified = float(_min(steps))
            if certified >= 1.0 - s:
                return True, d - closing * (1.0 - s)
            if certified < DISTANCE_PAYS * discrete:
                if not fresh:
                    # the bounds of the pairs that limit the step are stale: measure those
                    stale = moving[steps < 1.0 - s]
                    d = self._refresh(q0 if s == 0.0 else pin.interpolate(self.model, q0, q1, s), d, stale, closing, 1.0 - s)
                    fresh = True
                    measured = d.take(stale)
                    if _min(measured) <= 0.0 or _min(measured - margin.take(stale)) < 0.0:
                        return False, None
                    continue
                # close to contact: a distance buys little motion, plain checks are cheaper;
                # only for the pairs whose bound does not certify the rest of the piece
                close = moving[steps < 1.0 - s]
                if not self._discrete_rest(q0, q1, s, discrete, certified, close):
                    return False, None
                # the other pairs' bounds certified the rest of the piece and carry over;
                # the close ones are free at q1 (its sample was checked) but have no bound
                # better than 0: the next piece measures them alone, not every pair again
                left = d - closing * (1.0 - s)
                left[close] = 0.0
                return True, left
            s += certified
            d, fresh = d - closing * certified, False

    def _discrete_rest(self, q0: np.ndarray, q1: np.ndarray, s: float, discrete: float, certified: float,
                       close: np.ndarray | None = None) -> bool:
        """Samples from ``s`` (whose distances were measured, certifying ``[s, s +
        certified]``) to the end, at most ``discrete`` apart. With margins a sample covers
        the points within ``discrete / 2`` of it (module docstring), so the samples start
        at ``s + min(2 certified, discrete)``, which covers the rest of the first stretch.
        ``close`` (positions among the active pairs): the only pairs to check at the
        samples, the others' distance bounds certifying the rest of the piece (a hand
        near the object it approaches, not the whole robot)."""
        first = 1
        if self._margin.any():
            s, first = s + min(2.0 * certified, discrete, 1.0 - s), 0
        n = max(1, int(np.ceil((1.0 - s) / discrete)))
        few = close is not None and SUBSET_PAYS * close.size < len(self._pair_ids)
        pairs = [self._pair_ids[i] for i in close.tolist()] if few else []
        for k in _bisection_order(n):
            if k < first:
                continue
            q = pin.interpolate(self.model, q0, q1, s + (1.0 - s) * k / n)
            if not (self._pairs_free(q, pairs) if few else self._sample_free(q)):
                return False
        return True

    def _pairs_free(self, q: np.ndarray, pairs: list[int]) -> bool:
        """A sample of a segment free for the collision pairs ``pairs`` (indices of the
        geometry model), with the margins that cover the motion to the next."""
        self.checks += 1
        c = self.sampler
        pin.updateGeometryPlacements(c.model, c.data, c.geom, c.gdata, q)
        return not any(pin.computeCollision(c.geom, c.gdata, k) for k in pairs)


SPHERES_PAY = 20
"""A refresh tries the bounding spheres first when it has at least this many stale pairs:
their gaps cost about ten narrow-phase queries on convex hulls, and certify half of the
stale pairs or more on the bundled problems with many pairs (a third on a single arm)."""

PAIRWISE_REFRESH = 8
"""A refresh measures its near pairs one call each when they are at most this many, else
in one batched query over them (``setActiveCollisionPairs`` costs about as much as that
many calls from Python)."""


def _bounding_spheres(geom: pin.GeometryModel) -> tuple[np.ndarray, np.ndarray]:
    """Per geometry, the centre (in its own frame) and the radius of a sphere that holds
    it: about its local box's centre, through the farthest vertex of a convex shape or the
    box's corners, plus the shape's swept-sphere inflation; an unbounded shape (a plane)
    gets an infinite radius (never certified by it)."""
    centres, radii = np.zeros((len(geom.geometryObjects), 3)), np.zeros(len(geom.geometryObjects))
    for g, go in enumerate(geom.geometryObjects):
        shape = go.geometry
        shape.computeLocalAABB()
        centre, radius = np.asarray(shape.aabb_center, dtype=float), float(shape.aabb_radius)
        if isinstance(shape, coal.ConvexBase) and shape.num_points:
            points = np.asarray(shape.points(), dtype=float).reshape(-1, 3)
            radius = min(radius, float(np.max(np.linalg.norm(points - centre, axis=1))))
        if hasattr(shape, "getSweptSphereRadius"):
            radius += float(shape.getSweptSphereRadius())
        if np.isfinite(centre).all() and np.isfinite(radius):
            centres[g], radii[g] = centre, radius
        else:
            radii[g] = np.inf
    return centres, radii


def _placement_views(placements: list) -> tuple[np.ndarray, np.ndarray] | None:
    """``(rotations, translations)`` (n x 3 x 3, n x 3) of a ``GeometryData``'s placements
    (``oMg.tolist()``: references into one vector of SE3): two numpy views on that memory,
    current after each ``updateGeometryPlacements``, so that reading every placement costs
    no Python call per geometry; ``None`` where pinocchio's arrays are not views evenly
    spaced in one block (copies: the caller stacks them instead)."""
    rotations, translations = [m.rotation for m in placements], [m.translation for m in placements]
    if len(placements) < 2:
        return None
    at = np.array([t.__array_interface__["data"][0] for t in translations])
    rot_at = np.array([r.__array_interface__["data"][0] for r in rotations])
    stride = int(at[1] - at[0])
    if not ((np.diff(at) == stride).all() and (rot_at - at == rot_at[0] - at[0]).all()
            and translations[0].strides == (8,) and rotations[0].strides == (8, 24)):
        return None
    n = len(placements)
    views = (np.lib.stride_tricks.as_strided(rotations[0], (n, 3, 3), (stride, 8, 24), writeable=False),
             np.lib.stride_tricks.as_strided(translations[0], (n, 3), (stride, 8), writeable=False))
    if not (np.array_equal(views[0], np.array(rotations)) and np.array_equal(views[1], np.array(translations))):
        return None
    return views


class _Subset:
    """The geometry data of :meth:`ContinuousValidator._refresh`: its distance results per
    active pair, and its geometries' world placements as arrays (:func:`_placement_views`)
    for the bounding spheres' gaps in a few vectorized operations."""

    def __init__(self, checker: CollisionChecker, pair_ids: list[int], centres: np.ndarray) -> None:
        self.checker = checker  # kept alive: the validator's cache is keyed by its id
        self.gdata = pin.GeometryData(checker.geom)
        self.pair_ids = pair_ids
        self.results = [self.gdata.distanceResults[k] for k in pair_ids]
        self._placements = self.gdata.oMg.tolist()  # references into gdata, kept with the views
        self._views = _placement_views(self._placements)
        self._centres = centres[:, :, None]

    def sphere_gaps(self, a: np.ndarray, b: np.ndarray, radii: np.ndarray) -> np.ndarray:
        """Per pair ``(a[k], b[k])`` of geometries, the distance of their bounding spheres
        (``radii[k]``: the sum of theirs) at the last placements: a lower bound of their
        distance (negative where the spheres overlap)."""
        if self._views is None:
            rotations = np.array([m.rotation for m in self._placements])
            translations = np.array([m.translation for m in self._placements])
        else:
            rotations, translations = self._views
        # ``take`` and ufunc reductions: a fraction of the overhead of fancy indexing and
        # of the ndarray methods on these small arrays
        world = np.matmul(rotations, self._centres)[:, :, 0]
        world += translations
        gap = world.take(a, axis=0)
        gap -= world.take(b, axis=0)
        gap *= gap
        return np.sqrt(np.add.reduce(gap, axis=1)) - radii

    def distances(self, geom: pin.GeometryModel, pairs: np.ndarray, a: np.ndarray, b: np.ndarray) -> list[float]:
        """The distances of ``pairs`` (positions among the active pairs, ``a[k]`` and
        ``b[k]`` the geometries of active pair ``k``) at the last placements."""
        if pairs.size <= PAIRWISE_REFRESH:
            ids = self.pair_ids
            return [pin.computeDistance(geom, self.gdata, ids[i]).min_distance for i in pairs.tolist()]
        # one batched query over these pairs only: a third cheaper than one call per pair
        # from Python, the same distances
        active = np.zeros((len(geom.geometryObjects),) * 2, dtype=bool)
        a, b = a[pairs], b[pairs]
        active[a, b] = active[b, a] = True  # either order
        self.gdata.setActiveCollisionPairs(geom, active, True)
        pin.computeDistances(geom, self.gdata)
        return [self.results[i].min_distance for i in pairs.tolist()]


def _checker_with_margins(checker: CollisionChecker, margins: np.ndarray) -> CollisionChecker:
    """A checker of the same scene and active pairs that reports pair ``k`` in collision
    when its geometries are less than ``margins[k]`` apart; a pair of margin ``-inf`` is
    switched off (two bodies that touch by design, a held object and its gripper's body)."""
    out = CollisionChecker(checker.scene)
    out.set_active_pairs(np.asarray(checker.gdata.activeCollisionPairs, dtype=bool) & np.isfinite(margins))
    for req, m in zip(out.gdata.collisionRequests, margins):
        req.security_margin = float(m) if np.isfinite(m) else 0.0
    return out


@functools.lru_cache(maxsize=4096)
def _bisection_order(n: int) -> tuple[int, ...]:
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
    return tuple(out)



def _pair_index(geom: pin.GeometryModel, a: str, b: str) -> int:
    ia, ib = geom.getGeometryId(a), geom.getGeometryId(b)
    return geom.findCollisionPair(pin.CollisionPair(min(ia, ib), max(ia, ib)))

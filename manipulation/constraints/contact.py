"""Placement of an object's contact polygon on environment polygons (HPP's
ConvexShapeContact), its preplacement, and the placement complement."""

from __future__ import annotations

import math
from collections.abc import Sequence

import numpy as np
import pinocchio as pin

from .function import DifferentiableFunction
from .kinematics import Kinematics
from .polygon import _EYE2, _ZERO2, _ZERO22, ConvexPolygon

_INSIDE = (_ZERO2, _ZERO22)
from .transformation import RelativeTransformation

DEFAULT_MARGIN = 1e-4
"""Gap HPP keeps between a placed object and its support (``createPlacementConstraint``)."""

_Z_CROSS = np.array([[0.0, 1.0, 0.0], [-1.0, 0.0, 0.0], [0.0, 0.0, 0.0]])  # -skew(e_z)


def tilt(R: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    r"""``(e, de/du)``: the rotation vector taking :math:`e_z` to :math:`u = R e_z`, in
    the xy plane, :math:`e = \frac{\theta}{\sin\theta}(e_z \times u)_{xy}`,
    :math:`\theta = \angle(e_z, u)`. Zero iff z axes coincide, independent of the yaw
    (unlike :math:`\log_3`), smooth except at :math:`u = -e_z`."""
    ux, uy, uz = float(R[0, 2]), float(R[1, 2]), float(R[2, 2])
    s = math.hypot(ux, uy)
    if s < 1e-9:
        k = 1.0 / uz if uz > 0.0 else math.pi / max(s, 1e-12)
        dkx = dky = 0.0
        dkz = -k * k
    else:
        theta = math.atan2(s, uz)
        k = theta / s
        r2 = s * s + uz * uz
        # k = theta(s, uz) / s, s = |u_xy|: chain rule through s and uz
        dk_ds = (uz / r2 - k) / s
        dkx, dky = dk_ds * ux / s, dk_ds * uy / s
        dkz = -1.0 / r2
    e = np.array([-k * uy, k * ux])
    de = np.array(
        [
            [-uy * dkx, -uy * dky - k, -uy * dkz],
            [ux * dkx + k, ux * dky, ux * dkz],
        ]
    )
    return e, de


class _ContactState:
    __slots__ = ("pair", "M", "outside", "doutside", "inside")

    def __init__(self, pair: int, M: pin.SE3, outside: np.ndarray, doutside: np.ndarray) -> None:
        self.pair, self.M, self.outside, self.doutside = pair, M, outside, doutside
        self.inside = outside is _INSIDE[0]


class _PolygonPairs:
    """All (object polygon, environment polygon) pairs, each as a relative transformation
    from the environment contact frame (lifted by ``margin``) to the object one (z axis
    into the object), and the selection of the nearest pair."""

    def __init__(
        self,
        model: pin.Model,
        object_polygons: Sequence[ConvexPolygon],
        env_polygons: Sequence[ConvexPolygon],
        margin: float,
        lift: float = 0.0,
    ) -> None:
        self.lift = float(lift)  # part of ``margin`` the pair selection ignores (a preplacement's height)
        if not object_polygons or not env_polygons:
            raise ValueError("a placement needs at least one object and one environment polygon")
        flip = pin.SE3(np.diag([1.0, -1.0, -1.0]), np.zeros(3))  # z into the object
        lift = pin.SE3(np.eye(3), np.array([0.0, 0.0, float(margin)]))
        self.pairs: list[tuple[RelativeTransformation, ConvexPolygon, ConvexPolygon]] = []
        for o in object_polygons:
            for e in env_polygons:
                rt = RelativeTransformation(
                    model, e.frame, o.frame, e.contact_frame * lift, o.contact_frame * flip
                )
                self.pairs.append((rt, o, e))
        self.joints = frozenset().union(*(rt.depends_on_joints() for rt, _, _ in self.pairs))

    def state(self, kin: Kinematics, pair: int | None = None) -> _ContactState:
        """The nearest pair (HPP's criterion: in-plane offset^2 + normal distance^2, the
        distance measured to the placement under a preplacement: so that an object above a
        stack is preplaced over the surface it will be put on), or the given one."""
        if pair is not None or len(self.pairs) == 1:
            k = 0 if pair is None else pair
            rt, _, env = self.pairs[k]
            M = rt.relative_pose(kin)
            out, dout = env.polygon_2d.outside_offset(M.translation[:2])
            return _ContactState(k, M, out, dout)
        best = None
        candidates = range(len(self.pairs))
        for k in candidates:
            rt, _, env = self.pairs[k]
            M = rt.relative_pose(kin)
            p = M.translation
            out, dout = env.polygon_2d.outside_offset(p[:2])
            h = p[2] + self.lift
            dist = out @ out + h * h
            if best is None or dist < best[0]:
                best = (dist, _ContactState(k, M, out, dout))
        return best[1]

    def body_velocity_jacobian(self, kin: Kinematics, st: _ContactState) -> np.ndarray:
        return self.pairs[st.pair][0].body_velocity_jacobian(kin, st.M)

    def mapped_jacobian(self, kin: Kinematics, st: _ContactState, W: np.ndarray) -> np.ndarray:
        """``W @`` the body velocity Jacobian of the selected pair (``W``: k x 6)."""
        return self.pairs[st.pair][0].mapped_body_velocity_jacobian(kin, st.M, W)


class Placement(DifferentiableFunction):
    r"""Object contact polygon on the nearest environment polygon, 5 rows:

    .. math:: f = \begin{bmatrix} t_z - \text{margin} \\ t_{xy} - \Pi_P(t_{xy}) \\
              \mathrm{tilt}(R) \end{bmatrix}

    with :math:`(R, t)` the pose of the object contact frame (centre of its polygon, z
    into the object) in the environment contact frame (centre of the target polygon P,
    z along its normal), :math:`\Pi_P` the closest point of P (so rows 1-2 vanish when the
    centre is over P) and tilt the angle between the normals (:func:`tilt`). ``f = 0``:
    the surfaces are parallel, opposed, ``margin`` apart, the centre over P. With several
    polygons the pair is the nearest one at each evaluation, as in HPP's
    ``ConvexShapeContact`` (so a leaf, which must stay on one pair, is better made with
    :class:`ExplicitPlacement`, whose rhs holds the pair); a preplacement is the same with
    ``margin + distance`` (:func:`preplacement`).
    """

    def __init__(
        self,
        model: pin.Model,
        object_polygons: Sequence[ConvexPolygon],
        env_polygons: Sequence[ConvexPolygon],
        margin: float = DEFAULT_MARGIN,
        name: str = "placement",
        lift: float = 0.0,
    ) -> None:
        super().__init__(model, name, 5)
        self.margin = float(margin)
        self.object_polygons = tuple(object_polygons)
        self.env_polygons = tuple(env_polygons)
        self.pairs = _PolygonPairs(model, self.object_polygons, self.env_polygons, margin, lift)

    def depends_on_joints(self) -> frozenset[int]:
        return self.pairs.joints

    def evaluate(self, kin: Kinematics, jacobian: bool) -> tuple[np.ndarray, np.ndarray | None]:
        st = self.pairs.state(kin)
        R, t = st.M.rotation, st.M.translation
        e_tilt, de_du = tilt(R)
        value = np.empty(5)
        value[0] = t[2]
        value[1:3] = st.outside
        value[3:5] = e_tilt
        if not jacobian:
            return value, None
        # rows of the body velocity [v, w]: dt = R v, d(R e_z) = R (w x e_z) = -R [e_z]x w
        W = np.zeros((5, 6))
        W[0, :3] = R[2]
        if not st.inside:
            W[1:3, :3] = st.doutside @ R[:2]
        W[3:5, 3:] = de_du @ (R @ _Z_CROSS)
        return value, self.pairs.mapped_jacobian(kin, st, W)


class PlacementComplement(DifferentiableFunction):
    r"""What a placement leaves free, 3 rows: :math:`[\Pi_P(t_{xy}), (\log_3 R)_z]`, the
    position of the object's centre on the target polygon and its yaw, for the pair the
    ``placement`` selects. Compared with Equality, it holds the object in a transit leaf."""

    def __init__(self, placement: Placement, name: str | None = None) -> None:
        super().__init__(placement.model, name or f"{placement.name}/complement", 3)
        self.placement = placement

    def depends_on_joints(self) -> frozenset[int]:
        return self.placement.depends_on_joints()

    def evaluate(self, kin: Kinematics, jacobian: bool) -> tuple[np.ndarray, np.ndarray | None]:
        pairs = self.placement.pairs
        st = pairs.state(kin)
        R, t = st.M.rotation, st.M.translation
        value = np.empty(3)
        value[:2] = t[:2] - st.outside
        value[2] = pin.log3(R)[2]
        if not jacobian:
            return value, None
        W = np.zeros((3, 6))
        W[:2, :3] = R[:2] if st.inside else (_EYE2 - st.doutside) @ R[:2]
        W[2, 3:] = pin.Jlog3(R)[2]
        return value, pairs.mapped_jacobian(kin, st, W)


class ContactCentreOffset(DifferentiableFunction):
    r"""Rows 1-2 of ``placement`` alone, :math:`t_{xy} - \Pi_P(t_{xy})`: how far the object's
    contact centre is outside the target polygon (zero over it, with a zero Jacobian). What
    is left of a placement for an object moved within it (the plane and the normals kept
    by construction, see ``ExplicitPlacement.sliding_basis``)."""

    def __init__(self, placement: Placement, name: str | None = None) -> None:
        super().__init__(placement.model, name or f"{placement.name}/inside", 2)
        self.placement = placement
        self._zero = np.zeros((2, placement.model.nv))
        self._zero.flags.writeable = False
        # one pair on a fixed support (the common case): the centre alone, by two point
        # transformations, tells whether it is over the polygon
        self._centre = None
        if len(placement.pairs.pairs) == 1:
            rt, obj, env = placement.pairs.pairs[0]
            if not rt._a_moves and rt.frame_b is not None:
                centre_in_b = rt.M_b.translation.copy()
                self._centre = (rt._fixed_a_inv, rt.frame_b, centre_in_b, env.polygon_2d)

    def depends_on_joints(self) -> frozenset[int]:
        return self.placement.depends_on_joints()

    def evaluate(self, kin: Kinematics, jacobian: bool) -> tuple[np.ndarray, np.ndarray | None]:
        if self._centre is not None:
            a_inv, frame_b, centre_in_b, polygon = self._centre
            p = a_inv.act(kin.placement(frame_b).act(centre_in_b))
            if polygon.is_inside(p[:2]):
                return _ZERO2, (self._zero if jacobian else None)
        pairs = self.placement.pairs
        st = pairs.state(kin)
        if not jacobian:
            return st.outside, None
        if st.inside:
            return st.outside, self._zero
        W = np.zeros((2, 6))
        W[:, :3] = st.doutside @ st.M.rotation[:2]
        return st.outside, pairs.mapped_jacobian(kin, st, W)


def preplacement(
    model: pin.Model,
    object_polygons: Sequence[ConvexPolygon],
    env_polygons: Sequence[ConvexPolygon],
    distance: float,
    margin: float = DEFAULT_MARGIN,
    name: str = "preplacement",
) -> Placement:
    """The placement lifted by ``distance`` along the target normal (on the pair nearest
    to the placement, not to the lifted one)."""
    return Placement(model, object_polygons, env_polygons, margin + distance, name, lift=distance)


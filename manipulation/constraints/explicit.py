r"""Explicit constraints: the configuration of one joint as a function of the others,

.. math:: q_{out} = g(q_{in}, \text{rhs}),

solved by substitution (no Newton iteration). Each one also gives an implicit form
defining the same set, used when it cannot be solved explicitly in a set (its output is
already the output of another explicit constraint, or it would close a cycle).
"""

from __future__ import annotations

import math

from abc import ABC, abstractmethod
from collections.abc import Sequence

import numpy as np
import pinocchio as pin

from .contact import (
    DEFAULT_MARGIN,
    ContactCentreOffset,
    Placement,
    PlacementComplement,
    _PolygonPairs,
)
from .implicit import Comparison, Implicit
from .kinematics import (
    FrameRef,
    Kinematics,
    frame_id,
    frame_supporting_joints,
    joint_configuration_slots,
    joint_tangent_columns,
)
from .locked_joint import LockedJoint
from .polygon import ConvexPolygon
from .transformation import FULL_MASK, RelativeTransformation, pose_error, pose_from_error


class Explicit(ABC):
    """:math:`q_{out} = g(q_{in}, \\text{rhs})` with ``out`` the slots of ``output_joint``.

    ``output_jacobian`` is :math:`\\partial g/\\partial q` in the output joint's tangent
    space, ``nv_out x nv``; its columns on the output joint are zero (``output_joint`` is
    not among ``input_joints``).
    """

    def __init__(
        self, model: pin.Model, name: str, output_joint: int, input_joints: frozenset[int]
    ) -> None:
        self.model = model
        self.name = name
        self.output_joint = output_joint
        self.out_q = joint_configuration_slots(model, output_joint)
        self.out_v = joint_tangent_columns(model, output_joint)
        if output_joint in input_joints:
            raise ValueError(f"{name}: the output joint moves its own input frame")
        self.input_joints = input_joints

    @property
    @abstractmethod
    def parameterizable(self) -> bool:
        """Whether ``rhs_from`` takes the rhs from a configuration (a foliation)."""

    @abstractmethod
    def default_rhs(self) -> np.ndarray: ...

    @abstractmethod
    def output_configuration(self, kin: Kinematics, rhs: np.ndarray) -> np.ndarray: ...

    @abstractmethod
    def output_jacobian(self, kin: Kinematics, rhs: np.ndarray) -> np.ndarray: ...

    @abstractmethod
    def rhs_from(self, kin: Kinematics) -> np.ndarray:
        """The rhs of the leaf through the configuration ``kin`` was updated with (frame
        placements only are needed)."""

    @abstractmethod
    def as_implicit(self, priority: int = 0) -> tuple[Implicit, ...]:
        """Implicit constraints defining the same set (the same leaf, for a rhs)."""

    @abstractmethod
    def implicit_rhs(self, rhs: np.ndarray) -> tuple[np.ndarray, ...]:
        """The rhs of each of ``as_implicit()`` matching the explicit ``rhs``."""

    def as_state_implicit(self, priority: int = 0) -> tuple[Implicit, ...]:
        """Implicit constraints defining the union of all leaves (the parameterizable rows
        dropped): what a set solving it implicitly with its rhs taken from the input
        means. Equal to ``as_implicit`` when not parameterizable."""
        return self.as_implicit(priority)

    def state_implicit_rhs(self, rhs: np.ndarray) -> tuple[np.ndarray, ...]:
        return self.implicit_rhs(rhs)

    def sliding_basis(self, rhs: np.ndarray) -> np.ndarray | None:
        """``nv_out x k`` tangent directions of the output joint that move it within the
        state (from one leaf to the next) and keep every row of :meth:`as_state_implicit`
        exactly satisfied, at the output of ``rhs``; ``None`` when there is no such
        constant basis (then a set solves the state form implicitly)."""
        return None

    def sliding_implicit(self) -> tuple[Implicit, ...]:
        """The rows of :meth:`as_state_implicit` that moving the output along
        :meth:`sliding_basis` does not keep satisfied (bounds of the leaves' parameters)."""
        return ()

    def checked_rhs(self, rhs: np.ndarray) -> np.ndarray:
        out = np.array(rhs, dtype=float).reshape(-1)
        if out.shape != self.default_rhs().shape:
            raise ValueError(
                f"{self.name}: rhs of size {out.size}, expected {self.default_rhs().size}"
            )
        return out

    def __repr__(self) -> str:
        return f"{type(self).__name__}({self.name!r}, output={self.model.names[self.output_joint]!r})"


_se3_to_xyzquat = pin.SE3ToXYZQUAT
_CACHED_RHS = 256
"""How many right-hand sides an explicit constraint keeps its relative pose for."""


def _check_root_free_flyer(model: pin.Model, joint: int, name: str) -> None:
    if model.joints[joint].shortname() != "JointModelFreeFlyer" or model.parents[joint] != 0:
        raise ValueError(
            f"{name}: output joint {model.names[joint]!r} must be a free-flyer attached to "
            "the world (one per object)"
        )


class _FreeFlyerPose(Explicit):
    r"""The pose of a root free-flyer joint given in a parent frame:
    :math:`{}^oM_j = {}^oM_p(q)\, C(\text{rhs})`, so
    :math:`q_{out} = \mathrm{XYZQUAT}(P_j^{-1}\,{}^oM_j)` (:math:`P_j` the joint placement)
    and, the free-flyer velocity being the body velocity of its frame,
    :math:`\partial g/\partial q = \mathrm{Ad}_{C^{-1}} J_p` (:math:`J_p` LOCAL)."""

    def __init__(self, model, name, output_joint, input_joints):
        _check_root_free_flyer(model, output_joint, name)
        super().__init__(model, name, output_joint, input_joints)
        self._joint_placement_inv = model.jointPlacements[output_joint].inverse()
        self._joint_at_origin = model.jointPlacements[output_joint].isIdentity(1e-15)
        self._cache: tuple | None = None
        self._by_value: dict[bytes, tuple] = {}

    @abstractmethod
    def parent_frame(self, rhs: np.ndarray) -> int | None: ...

    @abstractmethod
    def relative(self, rhs: np.ndarray) -> pin.SE3:
        """:math:`C(\\text{rhs})`: the output joint frame in the parent frame."""

    def _relative_cached(self, rhs: np.ndarray) -> tuple:
        """``(rhs, C, Ad(C^-1) or None, constant output or None, parent frame)`` for ``rhs``
        (the adjoint only for an output that moves with its inputs, the constant for one
        that does not). A set keeps each rhs
        array unchanged until it replaces it, so the last one is recognized by identity; it
        is one tuple, replaced whole, so that threads sharing the constraint never see a
        key with another key's values. Behind it, the values by rhs bytes: the copies of a
        set (a leaf per tree node, per path) have rhs of their own, mostly equal."""
        cache = self._cache
        if cache is not None and cache[0] is rhs:
            return cache
        key = rhs.tobytes()
        known = self._by_value.get(key)
        if known is not None:
            cache = (rhs,) + known[1:]
        else:
            C = self.relative(rhs)
            constant = None
            parent = self.parent_frame(rhs)
            if not self.input_joints:
                # a frame on no joint is fixed in the world: its model placement is oMf
                oMp = pin.SE3.Identity() if parent is None else self.model.frames[parent].placement
                constant = self._configuration(oMp * C)
            cache = (rhs, C, C.inverse().action if constant is None else None, constant, parent)
            if len(self._by_value) >= _CACHED_RHS:
                self._by_value.clear()
            self._by_value[key] = cache
        self._cache = cache
        return cache

    def _configuration(self, oMj: pin.SE3) -> np.ndarray:
        if not self._joint_at_origin:
            oMj = self._joint_placement_inv * oMj
        return _se3_to_xyzquat(oMj)

    def output_configuration(self, kin: Kinematics | None, rhs: np.ndarray) -> np.ndarray:
        """``kin`` may be ``None`` when ``input_joints`` is empty (a fixed parent frame)."""
        _, C, _, constant, parent = self._relative_cached(rhs)
        if constant is not None:
            return constant
        return self._configuration(kin.placement(parent) * C)

    def output_jacobian(self, kin: Kinematics, rhs: np.ndarray) -> np.ndarray:
        _, C, Ad_C_inv, _, parent = self._relative_cached(rhs)
        if Ad_C_inv is None:
            Ad_C_inv = C.inverse().action
        return Ad_C_inv.dot(kin.local_jacobian(parent))  # @'s BLAS call, less overhead


class ExplicitRelativePose(_FreeFlyerPose):
    r"""Frame b (on a root free-flyer) held in frame a:
    :math:`({}^oM_a M_a)^{-1}\,{}^oM_b M_b = E(\text{rhs})`, :math:`E` the inverse of
    ``[t, log3 R]``. The object follows the gripper (grasp: a = gripper, b = handle,
    rhs = 0), or stays where it is relative to a frame (rows compared with EQUALITY take
    the rhs from a configuration). Implicit form: :class:`RelativeTransformation`."""

    def __init__(
        self,
        model: pin.Model,
        frame_a: FrameRef,
        frame_b: FrameRef,
        M_a: pin.SE3 | None = None,
        M_b: pin.SE3 | None = None,
        comparison: Sequence[Comparison] = (Comparison.EQUAL_TO_ZERO,) * 6,
        name: str | None = None,
    ) -> None:
        self.function = RelativeTransformation(model, frame_a, frame_b, M_a, M_b, FULL_MASK)
        self.comparison = tuple(comparison)
        if len(self.comparison) != 6 or not set(self.comparison) <= {
            Comparison.EQUAL_TO_ZERO,
            Comparison.EQUALITY,
        }:
            raise ValueError("explicit relative pose: 6 comparisons, EQUAL_TO_ZERO or EQUALITY")
        self._param_rows = np.array([c is Comparison.EQUALITY for c in self.comparison])
        fb = self.function.frame_b
        if fb is None:
            raise ValueError("explicit relative pose: frame b must be on an object")
        out = int(model.frames[fb].parentJoint)
        super().__init__(
            model,
            name or f"{self.function.name} (explicit)",
            out,
            frame_supporting_joints(model, self.function.frame_a),
        )
        # C(rhs) = M_a E(rhs) (F_b M_b)^-1, F_b the placement of frame b in its joint
        self._Mb_in_joint_inv = (model.frames[fb].placement * self.function.M_b).inverse()
        self._fixed_C = None if self.parameterizable else self._C(np.zeros(6))

    @property
    def parameterizable(self) -> bool:
        return bool(self._param_rows.any())

    def default_rhs(self) -> np.ndarray:
        return np.zeros(6)

    def parent_frame(self, rhs: np.ndarray) -> int | None:
        return self.function.frame_a

    def _C(self, rhs: np.ndarray) -> pin.SE3:
        return self.function.M_a * pose_from_error(rhs) * self._Mb_in_joint_inv

    def relative(self, rhs: np.ndarray) -> pin.SE3:
        return self._fixed_C if self._fixed_C is not None else self._C(rhs)

    def rhs_from(self, kin: Kinematics) -> np.ndarray:
        if self._fixed_C is not None:
            return np.zeros(6)  # no parameter row: the rhs is zero wherever q is
        value = pose_error(self.function.relative_pose(kin))
        return np.where(self._param_rows, value, 0.0)

    def checked_rhs(self, rhs: np.ndarray) -> np.ndarray:
        return np.where(self._param_rows, super().checked_rhs(rhs), 0.0)

    def as_implicit(self, priority: int = 0) -> tuple[Implicit, ...]:
        return (Implicit(self.function, self.comparison, priority, self.name),)

    def implicit_rhs(self, rhs: np.ndarray) -> tuple[np.ndarray, ...]:
        return (np.array(rhs, dtype=float),)

    def as_state_implicit(self, priority: int = 0) -> tuple[Implicit, ...]:
        if not self.parameterizable:
            return self.as_implicit(priority)
        f = self.function
        mask = tuple(not p for p in self._param_rows)
        rows = RelativeTransformation(self.model, f.frame_a, f.frame_b, f.M_a, f.M_b, mask)
        return (Implicit.equal_to_zero(rows, priority, self.name),)

    def state_implicit_rhs(self, rhs: np.ndarray) -> tuple[np.ndarray, ...]:
        if not self.parameterizable:
            return self.implicit_rhs(rhs)
        return (np.zeros(int((~self._param_rows).sum())),)


def explicit_grasp(
    model: pin.Model,
    gripper: FrameRef,
    handle: FrameRef,
    M_gripper: pin.SE3 | None = None,
    M_handle: pin.SE3 | None = None,
    name: str | None = None,
) -> ExplicitRelativePose:
    """A full 6-D grasp of a handle on a free-flying object: the object follows the
    gripper, :math:`{}^oM_{obj} = {}^oM_g M_g (F_h M_h)^{-1}` (gripper frame = handle frame)."""
    return ExplicitRelativePose(model, gripper, handle, M_gripper, M_handle, name=name)


def _rot_z(angle: float) -> np.ndarray:
    c, s = np.cos(angle), np.sin(angle)
    return np.array([[c, -s, 0.0], [s, c, 0.0], [0.0, 0.0, 1.0]])


class ExplicitPlacement(_FreeFlyerPose):
    r"""An object lying on a target polygon at a given planar pose, its root free-flyer
    given by the environment:

    .. math:: {}^oM_j = {}^oM_{env}\, F_{env}\, \mathrm{SE3}(R_z(\psi), [x, y, \text{margin}])\,
              (F_{joint} F_{obj})^{-1}, \qquad \text{rhs} = [k, x, y, \psi]

    with :math:`k` the (object, environment) polygon pair, :math:`(x, y)` the object
    centre in the target contact frame and :math:`\psi` its yaw. ``rhs_from`` picks the
    nearest pair, clamps the centre into the target polygon and takes the yaw of the
    swing-twist decomposition, so it also projects any object pose onto the placement
    (this is how a set projects on a *state*, see ``ConstraintSet(rhs_from_input=...)``).
    Implicit form: :class:`Placement` = 0 and :class:`PlacementComplement` = (x, y, psi).
    """

    def __init__(
        self,
        model: pin.Model,
        object_polygons: Sequence[ConvexPolygon],
        env_polygons: Sequence[ConvexPolygon],
        margin: float = DEFAULT_MARGIN,
        name: str = "placement (explicit)",
    ) -> None:
        self.pairs = _PolygonPairs(model, object_polygons, env_polygons, margin)
        self.margin = float(margin)
        self.object_polygons = tuple(object_polygons)
        self.env_polygons = tuple(env_polygons)
        joints = {
            int(model.frames[frame_id(model, o.frame)].parentJoint) if o.frame is not None else 0
            for o in object_polygons
        }
        if len(joints) != 1 or 0 in joints:
            raise ValueError(f"{name}: the object polygons must all be on one object joint")
        out = joints.pop()
        inputs = frozenset().union(
            *(frame_supporting_joints(model, frame_id(model, e.frame)) for e in env_polygons)
        )
        super().__init__(model, name, out, inputs)
        # per pair: parent frame, F_env (lifted), (F_joint F_obj)^-1
        self._pair_data = []
        self._sliding = []
        for rt, _, _ in self.pairs.pairs:
            in_joint = model.frames[rt.frame_b].placement * rt.M_b
            self._pair_data.append((rt.frame_a, rt.M_a, in_joint.inverse()))
            if not self.input_joints:
                # the object contact frame C = oMj F (F in the joint) slides as C X,
                # X = SE3(Rz(psi), [u, v, 0]): joint body velocity Ad_F [u, v, 0, 0, 0, psi]
                self._sliding.append(in_joint.action[:, [0, 1, 5]].copy())

    @property
    def parameterizable(self) -> bool:
        return True

    def default_rhs(self) -> np.ndarray:
        return np.zeros(4)

    def parent_frame(self, rhs: np.ndarray) -> int | None:
        return self._pair_data[int(rhs[0])][0]

    def relative(self, rhs: np.ndarray) -> pin.SE3:
        _, F_env, obj_inv = self._pair_data[int(rhs[0])]
        planar = pin.SE3(_rot_z(rhs[3]), np.array([rhs[1], rhs[2], 0.0]))
        return F_env * planar * obj_inv

    def rhs_from(self, kin: Kinematics) -> np.ndarray:
        st = self.pairs.state(kin)
        (r00, r01, _), (r10, r11, _), _ = st.M.rotation.tolist()  # floats: no numpy scalars
        (x, y, _), (ox, oy) = st.M.translation.tolist(), st.outside.tolist()
        return np.array([float(st.pair), x - ox, y - oy, math.atan2(r10 - r01, r00 + r11)])

    def sliding_basis(self, rhs: np.ndarray) -> np.ndarray | None:
        r"""On a fixed support, the object slides on the pair ``rhs[0]``: the body
        velocities :math:`\mathrm{Ad}_F\,[u, v, 0, 0, 0, \psi]` of its joint, :math:`F` the
        object contact frame in the joint frame (6 x 3, constant)."""
        return self._sliding[int(rhs[0])] if self._sliding else None

    def sliding_implicit(self) -> tuple[Implicit, ...]:
        """The contact centre over the target polygon (:class:`ContactCentreOffset`)."""
        placement = Placement(
            self.model, self.object_polygons, self.env_polygons, self.margin, self.name
        )
        return (Implicit.equal_to_zero(ContactCentreOffset(placement)),)

    def checked_rhs(self, rhs: np.ndarray) -> np.ndarray:
        out = super().checked_rhs(rhs)
        if not 0 <= int(out[0]) < len(self.pairs.pairs) or out[0] != int(out[0]):
            raise ValueError(f"{self.name}: rhs[0] = {out[0]} is not a polygon pair index")
        return out

    def as_implicit(self, priority: int = 0) -> tuple[Implicit, ...]:
        placement = Placement(
            self.model, self.object_polygons, self.env_polygons, self.margin, self.name
        )
        return (
            Implicit.equal_to_zero(placement, priority),
            Implicit.equality(PlacementComplement(placement), priority),
        )

    def implicit_rhs(self, rhs: np.ndarray) -> tuple[np.ndarray, ...]:
        return (np.zeros(5), np.array(rhs[1:4], dtype=float))

    def as_state_implicit(self, priority: int = 0) -> tuple[Implicit, ...]:
        return self.as_implicit(priority)[:1]

    def state_implicit_rhs(self, rhs: np.ndarray) -> tuple[np.ndarray, ...]:
        return (np.zeros(5),)


class ExplicitLockedJoint(Explicit):
    """A joint set to a value: ``q_j = rhs``, with no input. ``parameterizable``: the rhs
    is taken from a configuration (the joint stays where it is along a leaf); otherwise
    it stays ``value``. Implicit form: :class:`LockedJoint`."""

    def __init__(
        self,
        model: pin.Model,
        joint: int | str,
        value: np.ndarray,
        parameterizable: bool = False,
        name: str | None = None,
    ) -> None:
        self.function = LockedJoint(model, joint, value)
        super().__init__(
            model, name or f"{self.function.name} (explicit)", self.function.joint, frozenset()
        )
        self._parameterizable = bool(parameterizable)
        self._zero_jacobian = np.zeros((len(self.out_v), model.nv))

    @property
    def parameterizable(self) -> bool:
        return self._parameterizable

    def default_rhs(self) -> np.ndarray:
        return self.function.locked_value.copy()

    def output_configuration(self, kin: Kinematics, rhs: np.ndarray) -> np.ndarray:
        return rhs

    def output_jacobian(self, kin: Kinematics, rhs: np.ndarray) -> np.ndarray:
        return self._zero_jacobian

    def rhs_from(self, kin: Kinematics) -> np.ndarray:
        if not self._parameterizable:
            return self.default_rhs()
        return np.array(kin.q[self.out_q], dtype=float)

    def as_implicit(self, priority: int = 0) -> tuple[Implicit, ...]:
        comp = Comparison.EQUALITY if self._parameterizable else Comparison.EQUAL_TO_ZERO
        return (Implicit(self.function, (comp,) * self.function.output_size, priority, self.name),)

    def as_state_implicit(self, priority: int = 0) -> tuple[Implicit, ...]:
        return () if self._parameterizable else self.as_implicit(priority)

    def state_implicit_rhs(self, rhs: np.ndarray) -> tuple[np.ndarray, ...]:
        return () if self._parameterizable else self.implicit_rhs(rhs)

    def implicit_rhs(self, rhs: np.ndarray) -> tuple[np.ndarray, ...]:
        # rhs (-) value: exact since q (-) value = rhs (-) value  <=>  q = rhs
        a, b = pin.neutral(self.model), pin.neutral(self.model)
        a[self.out_q] = self.function.locked_value
        b[self.out_q] = rhs
        return (pin.difference(self.model, a, b)[self.out_v],)

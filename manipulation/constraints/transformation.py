"""Relative and absolute poses of frames: grasp, pregrasp, dual grasp, frame targets."""

from __future__ import annotations

from collections.abc import Sequence

import numpy as np
import pinocchio as pin

from .function import DifferentiableFunction
from .kinematics import LOCAL, FrameRef, Kinematics, frame_id, frame_jacobian, frame_supporting_joints

_log3 = pin.log3
_Jlog3 = pin.Jlog3
_concatenate = np.concatenate
_dot = np.dot

Mask6 = Sequence[bool]
FULL_MASK: tuple[bool, ...] = (True,) * 6


def _mask_rows(mask: Mask6) -> np.ndarray:
    mask = tuple(bool(m) for m in mask)
    if len(mask) != 6:
        raise ValueError(f"a mask has 6 booleans (tx ty tz rx ry rz), got {len(mask)}")
    return np.flatnonzero(mask)


def complement_mask(mask: Mask6) -> tuple[bool, ...]:
    """The rows a partial ``mask`` leaves free."""
    return tuple(not bool(m) for m in mask)


def pose_error(M: pin.SE3) -> np.ndarray:
    """``[t, log3(R)]`` of ``M``: the 6-vector every transformation constraint compares."""
    return np.concatenate((M.translation, pin.log3(M.rotation)))


def pose_from_error(e: np.ndarray) -> pin.SE3:
    """Inverse of :func:`pose_error`: ``SE3(exp3(e[3:]), e[:3])``."""
    return pin.SE3(pin.exp3(np.asarray(e[3:6], dtype=float)), np.asarray(e[:3], dtype=float))


class RelativeTransformation(DifferentiableFunction):
    r"""Pose of frame b (with offset) in frame a (with offset), masked.

    .. math::
        M(q) = \left({}^oM_a(q)\, M_a\right)^{-1}\, {}^oM_b(q)\, M_b, \qquad
        f(q) = S \begin{bmatrix} t(M) \\ \log_3 R(M) \end{bmatrix}

    where :math:`S` keeps the rows of ``mask`` (tx ty tz rx ry rz, in frame a').
    A grasp is ``frame_a`` = gripper, ``frame_b`` = handle, both with their offsets:
    :math:`f = 0` puts the gripper frame on the handle frame. ``frame_a=None`` is the
    world, then ``M_a`` is a fixed reference pose (see :class:`Transformation`).

    Jacobian: with :math:`J_a, J_b` the LOCAL frame Jacobians, the body velocity of
    :math:`M` is :math:`\xi = \mathrm{Ad}_{M_b^{-1}} J_b - \mathrm{Ad}_{(M_a M)^{-1}} J_a`
    and :math:`\dot t = R\,\xi_v`, :math:`\dot{\log_3 R} = J_{\log_3}(R)\,\xi_\omega`.
    """

    def __init__(
        self,
        model: pin.Model,
        frame_a: FrameRef,
        frame_b: FrameRef,
        M_a: pin.SE3 | None = None,
        M_b: pin.SE3 | None = None,
        mask: Mask6 = FULL_MASK,
        name: str | None = None,
    ) -> None:
        self.frame_a = frame_id(model, frame_a)
        self.frame_b = frame_id(model, frame_b)
        self.M_a = pin.SE3.Identity() if M_a is None else pin.SE3(M_a)
        self.M_b = pin.SE3.Identity() if M_b is None else pin.SE3(M_b)
        self.mask = tuple(bool(m) for m in mask)
        self.rows = _mask_rows(self.mask)
        if name is None:
            na = "world" if self.frame_a is None else model.frames[self.frame_a].name
            nb = "world" if self.frame_b is None else model.frames[self.frame_b].name
            name = f"pose of {nb} in {na}"
        super().__init__(model, name, len(self.rows))
        self._Ad_Mb_inv = self.M_b.inverse().action
        self._Ma_inv = self.M_a.inverse()
        # identity offsets are the common case (the scene names the frames): skip them
        self._a_identity = self.M_a.isIdentity(1e-15)
        self._b_identity = self.M_b.isIdentity(1e-15)
        self._full = len(self.rows) == 6
        # a frame on the universe (world, table, ground) has a zero Jacobian: skip it
        self._a_moves = self.frame_a is not None and model.frames[self.frame_a].parentJoint != 0
        self._b_moves = self.frame_b is not None and model.frames[self.frame_b].parentJoint != 0
        # where mapped_body_velocity_jacobian applies W last (not folded into Ad(M_b^-1))
        self._blocks_last = self._a_moves or (self._b_moves and self._b_identity)
        self._zero = np.zeros((6, model.nv))
        # a fixed frame a: (oMa M_a)^-1 once for all (frames on the universe have their
        # model placement as world placement)
        if not self._a_moves:
            oMa = pin.SE3.Identity() if self.frame_a is None else model.frames[self.frame_a].placement
            self._fixed_a_inv = (oMa * self.M_a).inverse()

    def depends_on_joints(self) -> frozenset[int]:
        return frame_supporting_joints(self.model, self.frame_a) | frame_supporting_joints(
            self.model, self.frame_b
        )

    def relative_pose(self, kin: Kinematics) -> pin.SE3:
        """The unmasked :math:`M(q)`."""
        oMf = kin.oMf
        # a frame b on the universe is its own placement in oMf too
        oMb = oMf[self.frame_b] if self.frame_b is not None else pin.SE3.Identity()
        if not self._b_identity:
            oMb = oMb * self.M_b
        if not self._a_moves:
            return self._fixed_a_inv * oMb
        oMa = oMf[self.frame_a]
        if not self._a_identity:
            oMa = oMa * self.M_a
        return oMa.actInv(oMb)

    def body_velocity_jacobian(self, kin: Kinematics, M: pin.SE3) -> np.ndarray:
        """6 x nv map from the tangent space to the body velocity ``M^-1 dM`` of ``M``."""
        model, data = kin.model, kin.data
        if self._b_moves:
            xi = frame_jacobian(model, data, self.frame_b, LOCAL)
            if not self._b_identity:
                xi = self._Ad_Mb_inv.dot(xi)
        else:
            xi = self._zero
        if self._a_moves:
            # (M_a M)^-1 = M^-1 M_a^-1: maps frame-a velocities into the body frame of M
            Minv = M.inverse()
            Ad = (Minv if self._a_identity else Minv * self._Ma_inv).action
            xi = xi - Ad.dot(frame_jacobian(model, data, self.frame_a, LOCAL))
        return xi

    def mapped_body_velocity_jacobian(self, kin: Kinematics, M: pin.SE3, W: np.ndarray) -> np.ndarray:
        """``W @ body_velocity_jacobian(kin, M)`` (``W``: k x 6), the 6 x 6 products first:
        one k x nv product instead of 6 x nv ones (ndarray.dot: the BLAS call of @ without
        the gufunc's overhead, the same bits)."""
        if not self._a_moves:
            if not self._b_moves:
                return np.zeros((W.shape[0], self.model.nv))
            if not self._b_identity:
                W = W.dot(self._Ad_Mb_inv)
            return W.dot(frame_jacobian(kin.model, kin.data, self.frame_b, LOCAL))
        return W.dot(self.body_velocity_jacobian(kin, M))

    def full_error(self, kin: Kinematics, jacobian: bool) -> tuple[np.ndarray, np.ndarray | None]:
        """``([t, log3 R], 6 x nv Jacobian)`` before the mask."""
        return self._error(kin, jacobian, None)

    def _error(
        self, kin: Kinematics, jacobian: bool, rows: np.ndarray | None
    ) -> tuple[np.ndarray, np.ndarray | None]:
        M = self.relative_pose(kin)
        R = M.rotation
        value = _concatenate((M.translation, _log3(R)))
        if rows is not None:
            value = value[rows]
        if not jacobian:
            return value, None
        # dt = R v, d log3 R = Jlog3(R) w, for the body velocity [v, w] of M
        if rows is None and self._blocks_last:
            # W = diag(R, Jlog3 R) applied as its two blocks: the same bits as the 6 x 6
            # product (zeros add nothing), without building W
            xi = self.body_velocity_jacobian(kin, M)
            J = np.empty(xi.shape)
            _dot(R, xi[:3], J[:3])
            _dot(_Jlog3(R), xi[3:], J[3:])
            return value, J
        W = np.zeros((6, 6))
        W[:3, :3] = R
        W[3:, 3:] = _Jlog3(R)
        if rows is not None:
            W = W[rows]
        return value, self.mapped_body_velocity_jacobian(kin, M, W)

    def evaluate(self, kin: Kinematics, jacobian: bool) -> tuple[np.ndarray, np.ndarray | None]:
        return self._error(kin, jacobian, None if self._full else self.rows)


class Transformation(RelativeTransformation):
    r"""Absolute pose of a frame (with offset) with respect to a fixed ``reference``:
    :math:`f(q) = S\,[t, \log_3 R](\mathrm{ref}^{-1}\, {}^oM_f(q)\, M_f)`."""

    def __init__(
        self,
        model: pin.Model,
        frame: FrameRef,
        M_offset: pin.SE3 | None = None,
        reference: pin.SE3 | None = None,
        mask: Mask6 = FULL_MASK,
        name: str | None = None,
    ) -> None:
        super().__init__(model, None, frame, reference, M_offset, mask, name)


def pregrasp_offset(M_gripper: pin.SE3, clearance: float) -> pin.SE3:
    r"""Gripper offset that makes a grasp constraint a pregrasp one.

    HPP's ``Handle::createPreGrasp``: :math:`M_g' = M_g\,\mathrm{SE3}(I, [c, 0, 0])`, so that
    :math:`{}^oM_g M_g' = {}^oM_h M_h` puts the gripper frame at :math:`-c` along the x
    (approach) axis of the handle, with ``c`` = handle clearance + gripper clearance.
    """
    return pin.SE3(M_gripper) * pin.SE3(np.eye(3), np.array([float(clearance), 0.0, 0.0]))


def grasp(
    model: pin.Model,
    gripper: FrameRef,
    handle: FrameRef,
    M_gripper: pin.SE3 | None = None,
    M_handle: pin.SE3 | None = None,
    mask: Mask6 = FULL_MASK,
    name: str | None = None,
) -> RelativeTransformation:
    """Grasp: gripper frame = handle frame on the rows of ``mask`` (handle axes)."""
    return RelativeTransformation(model, gripper, handle, M_gripper, M_handle, mask, name)


def grasp_complement(
    model: pin.Model,
    gripper: FrameRef,
    handle: FrameRef,
    M_gripper: pin.SE3 | None = None,
    M_handle: pin.SE3 | None = None,
    mask: Mask6 = FULL_MASK,
    name: str | None = None,
) -> RelativeTransformation | None:
    """The rows a partial grasp leaves free (``None`` for a full 6-D grasp); compared with
    Equality, it fixes the relative pose in a transfer leaf."""
    cmask = complement_mask(mask)
    if not any(cmask):
        return None
    return RelativeTransformation(model, gripper, handle, M_gripper, M_handle, cmask, name)


def pregrasp(
    model: pin.Model,
    gripper: FrameRef,
    handle: FrameRef,
    clearance: float,
    M_gripper: pin.SE3 | None = None,
    M_handle: pin.SE3 | None = None,
    mask: Mask6 = FULL_MASK,
    name: str | None = None,
) -> RelativeTransformation:
    """Pregrasp: the grasp with the gripper backed off by ``clearance`` (see
    :func:`pregrasp_offset`)."""
    Mg = pin.SE3.Identity() if M_gripper is None else M_gripper
    return RelativeTransformation(
        model, gripper, handle, pregrasp_offset(Mg, clearance), M_handle, mask, name
    )

r"""The centre of mass of a robot (the bodies below its root joint) in the frame of one of
its feet: HPP's ``relative-com`` and the support-polygon inequality of static stability.

With :math:`c(q)` the world CoM of the subtree of ``root_joint`` and
:math:`{}^oM_f = (R, p)` the foot frame,

.. math:: r(q) = R^\top (c - p), \qquad
          \dot r = R^\top J_c\,\dot q - J_v\,\dot q + [r]_\times J_\omega\,\dot q

(:math:`J_c` pinocchio's ``jacobianSubtreeCenterOfMass``, world frame; :math:`J_v,
J_\omega` the foot's LOCAL frame Jacobian rows), since :math:`\dot R = R[\omega]_\times`
gives :math:`\tfrac{d}{dt}R^\top = -[\omega]_\times R^\top`.
"""

from __future__ import annotations

import numpy as np
import pinocchio as pin

from .function import DifferentiableFunction
from .kinematics import Kinematics, frame_id


def subtree_com(model: pin.Model, data: pin.Data, q: np.ndarray, root_joint: int) -> np.ndarray:
    """World position of the centre of mass of the bodies below ``root_joint`` (pinocchio
    keeps a subtree's CoM in its joint's frame)."""
    pin.centerOfMass(model, data, q, True)
    return data.oMi[root_joint].act(data.com[root_joint])


def _skew(v: np.ndarray) -> np.ndarray:
    x, y, z = v.tolist()  # Python floats, one flat list: numpy's fastest array literal
    return np.array([0.0, -z, y, z, 0.0, -x, -y, x, 0.0]).reshape(3, 3)


_POSITION = pin.KinematicLevel.POSITION


class ComInFoot(DifferentiableFunction):
    """:math:`r(q) - r_0`: the CoM of the subtree of ``root_joint`` in the frame of
    ``foot`` minus ``reference`` (3 rows; ``relative-com`` = 0 with ``reference`` its
    initial value)."""

    def __init__(self, model: pin.Model, root_joint: int, foot, reference: np.ndarray | None = None,
                 name: str = "relative-com") -> None:
        self.root_joint = int(root_joint)
        self.foot = frame_id(model, foot)
        self.reference = np.zeros(3) if reference is None else np.asarray(reference, dtype=float)
        self._data = pin.Data(model)  # not createData(): see Kinematics
        super().__init__(model, name, 3)

    def depends_on_joints(self) -> frozenset[int]:
        return frozenset(int(j) for j in range(1, self.model.njoints)
                         if self.root_joint in self.model.supports[j])

    def com_in_foot(self, kin: Kinematics, jacobian: bool) -> tuple[np.ndarray, np.ndarray | None]:
        """``(r, dr/dq)`` before the reference is subtracted."""
        M = kin.placement(self.foot)
        R, p = M.rotation, M.translation
        own = isinstance(kin, Kinematics) and kin.model is self.model
        # a Kinematics holds the forward kinematics of kin.q (and, for a Jacobian, the joint
        # Jacobians the frame Jacobians read too): the CoM and its Jacobian from those
        # rather than two more passes over the model on a data of its own
        data = kin.data if own else self._data
        root = self.root_joint
        if own:
            pin.centerOfMass(self.model, data, _POSITION, True)
            c = kin.oMi[root].act(kin.com[root])
        else:
            c = subtree_com(self.model, data, kin.q, root)
        Rt = R.T
        r = Rt.dot(c - p)  # ndarray.dot: @'s BLAS call without the gufunc's overhead
        if not jacobian:
            return r, None
        if own:
            Jc = pin.jacobianSubtreeCenterOfMass(self.model, data, root)
        else:
            Jc = pin.jacobianSubtreeCenterOfMass(self.model, data, kin.q, root)
        Jf = kin.local_jacobian(self.foot)
        J = Rt.dot(Jc)
        J -= Jf[:3]
        J += _skew(r).dot(Jf[3:])
        return r, J

    def evaluate(self, kin: Kinematics, jacobian: bool):
        r, J = self.com_in_foot(kin, jacobian)
        return r - self.reference, J


class ComInPolygon(ComInFoot):
    r""":math:`N r_{xy} - b` (one row per edge): :math:`\le 0` keeps the CoM's projection on
    the foot's x-y plane inside the polygon :math:`N p \le b` (an INFERIOR comparison)."""

    def __init__(self, model: pin.Model, root_joint: int, foot, normals: np.ndarray, offsets: np.ndarray,
                 name: str = "com-in-support") -> None:
        self.normals = np.asarray(normals, dtype=float)
        self.offsets = np.asarray(offsets, dtype=float)
        super().__init__(model, root_joint, foot, None, name)
        self.output_size = len(self.offsets)

    def evaluate(self, kin: Kinematics, jacobian: bool):
        r, J = self.com_in_foot(kin, jacobian)
        return self.normals @ r[:2] - self.offsets, (None if J is None else self.normals @ J[:2])

"""One pinocchio ``Data`` per model, updated once per solver iteration.

Every function of this package reads frame placements and LOCAL frame Jacobians from a
:class:`Kinematics` that was updated for the configuration under evaluation, so the
forward kinematics of a whole constraint set costs one pinocchio call, not one per
constraint.
"""

from __future__ import annotations

import numpy as np
import pinocchio as pin

FrameRef = int | str | None
"""A frame of the model by id or name; ``None`` is the world (universe) frame."""


def frame_id(model: pin.Model, frame: FrameRef) -> int | None:
    """Id of ``frame`` in ``model``; ``None`` stays ``None`` (world)."""
    if frame is None:
        return None
    if isinstance(frame, str):
        if not model.existFrame(frame):
            raise KeyError(f"no frame named {frame!r} in the model")
        return int(model.getFrameId(frame))
    if not 0 <= int(frame) < model.nframes:
        raise KeyError(f"frame id {frame} out of range (nframes = {model.nframes})")
    return int(frame)


def joint_id(model: pin.Model, joint: int | str) -> int:
    """Id of ``joint`` (name or id) in ``model``."""
    if isinstance(joint, str):
        if not model.existJointName(joint):
            raise KeyError(f"no joint named {joint!r} in the model")
        return int(model.getJointId(joint))
    if not 0 < int(joint) < model.njoints:
        raise KeyError(f"joint id {joint} out of range (njoints = {model.njoints})")
    return int(joint)


def frame_supporting_joints(model: pin.Model, frame: int | None) -> frozenset[int]:
    """Joints whose motion moves ``frame`` (its parent joint and all joints above it)."""
    if frame is None:
        return frozenset()
    parent = model.frames[frame].parentJoint
    return frozenset(int(j) for j in model.supports[parent] if j != 0)


def joint_tangent_columns(model: pin.Model, joint: int) -> np.ndarray:
    """Tangent-space (velocity) indices of ``joint``."""
    j = model.joints[joint]
    return np.arange(j.idx_v, j.idx_v + j.nv)


def joint_configuration_slots(model: pin.Model, joint: int) -> np.ndarray:
    """Configuration-vector indices of ``joint``."""
    j = model.joints[joint]
    return np.arange(j.idx_q, j.idx_q + j.nq)


class Kinematics:
    """A model, its ``Data``, and the configuration they were last updated for.

    ``update(q, jacobians=True)`` runs ``computeJointJacobians`` (which includes the
    forward kinematics) and ``updateFramePlacements``; with ``jacobians=False`` only
    ``framesForwardKinematics``, and ``add_jacobians()`` then completes it (the joint
    Jacobians from the placements already computed, bitwise the same as the full update:
    a Newton try that is rejected, or that converges, needs no Jacobian). Not
    thread-safe: one ``Kinematics`` per thread.
    """

    __slots__ = ("model", "data", "q", "jacobians", "oMf", "oMi", "com", "_zero6")

    def __init__(self, model: pin.Model, data: pin.Data | None = None) -> None:
        self.model = model
        # pin.Data(model), not model.createData(): the same Data, fifty times faster to make
        # in these bindings (6 ms for a humanoid, and every constraint set makes one)
        self.data = pin.Data(model) if data is None else data
        # data's vectors (each attribute access costs a binding call)
        self.oMf = self.data.oMf
        self.oMi = self.data.oMi
        self.com = self.data.com
        self._zero6 = np.zeros((6, model.nv))
        self.q = pin.neutral(model)
        self.jacobians = False
        """Whether the joint Jacobians of ``q`` are computed."""

    def __reduce__(self):
        # oMf, oMi, com must stay data's own vectors (a pickle or deep copy would make others)
        return (Kinematics, (self.model, self.data))

    def update(self, q: np.ndarray, jacobians: bool = True) -> None:
        self.q = q
        self.jacobians = jacobians
        if jacobians:
            _joint_jacobians(self.model, self.data, q)
            _frame_placements(self.model, self.data)
        else:
            _frames_forward_kinematics(self.model, self.data, q)

    def add_jacobians(self) -> None:
        """The joint Jacobians of ``q`` after an ``update(q, jacobians=False)`` (``q`` not
        modified since)."""
        if not self.jacobians:
            _joint_jacobians(self.model, self.data)
            self.jacobians = True

    def placement(self, frame: int | None) -> pin.SE3:
        """World placement oMf of ``frame`` (identity for the world). A live reference."""
        if frame is None:
            return pin.SE3.Identity()
        return self.oMf[frame]

    def local_jacobian(self, frame: int | None) -> np.ndarray:
        """6 x nv Jacobian of ``frame`` in its own (LOCAL) frame, rows [v; w]."""
        if frame is None:
            return self._zero6
        return frame_jacobian(self.model, self.data, frame, LOCAL)


# module-level names for the bindings called at every evaluation (no attribute lookups)
_joint_jacobians = pin.computeJointJacobians
_frame_placements = pin.updateFramePlacements
_frames_forward_kinematics = pin.framesForwardKinematics
frame_jacobian = pin.getFrameJacobian
LOCAL = pin.LOCAL

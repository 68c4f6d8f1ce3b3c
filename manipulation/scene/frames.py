"""What the scene knows about each named thing of the problem: frozen records holding
pinocchio frame ids and placements, so later stages never look names up again."""

from __future__ import annotations

from dataclasses import dataclass
from typing import Literal

import numpy as np
import pinocchio as pin


@dataclass(frozen=True)
class FingerHold:
    joints: tuple[str, ...]  # robot-prefixed joint names
    open: tuple[float, ...]
    closed: tuple[float, ...]


@dataclass(frozen=True)
class GripperFrame:
    """A gripper: frame ``frame_id`` of the composite model; its placement on its joint is
    the link placement times the gripper pose."""

    name: str  # '<robot>/<gripper>' or '<object>/<gripper>'
    robot: str  # the robot, or the object, that carries it
    link: str  # robot-prefixed link (body frame) name
    frame_id: int
    clearance: float
    hold: Literal["weld"] | FingerHold
    on_object: bool = False  # carried by an object (a magnet): it moves with whoever holds that object


@dataclass(frozen=True)
class HandleFrame:
    """A handle: frame on an object. ``mask`` selects the constrained rows of the grasp
    (translation x y z, rotation x y z); a symmetric handle leaves one rotation free."""

    name: str  # '<object>/<handle>'
    object: str
    frame_id: int
    placement: pin.SE3  # handle frame in the object's root (free-flyer) frame
    clearance: float
    mask: tuple[bool, bool, bool, bool, bool, bool]

    @property
    def is_partial(self) -> bool:
        return not all(self.mask)


@dataclass(frozen=True)
class ContactSurface:
    """A convex polygon on a body: vertices in the frame ``frame_id`` (the body frame of an
    object, or a fixed frame of the environment), counter-clockwise about ``normal``."""

    name: str  # '<body>/<surface>'
    owner: str  # object or environment body name
    on_object: bool
    frame_id: int
    joint_id: int  # 0 for the environment
    vertices: np.ndarray  # (N, 3) in the frame
    normal: np.ndarray  # (3,) unit, in the frame

    @property
    def centre(self) -> np.ndarray:
        return self.vertices.mean(axis=0)


@dataclass(frozen=True)
class ObjectInfo:
    name: str
    joint_id: int
    idx_q: int  # first of 7 configuration variables x y z qx qy qz qw
    idx_v: int  # first of 6 velocity variables
    frame_id: int  # the object's body frame (root link)
    mass: float


@dataclass(frozen=True)
class MarkerFrame:
    name: str  # '<body>/<marker>'
    owner: str
    frame_id: int
    dictionary: str
    marker_id: int
    size: float


@dataclass(frozen=True)
class CameraFrame:
    name: str
    frame_id: int  # pose of the optical frame (z forward, x right, y down)
    parent: str | None
    resolution: tuple[int, int]
    fovy: float
    rate: float


@dataclass(frozen=True)
class LayoutEntry:
    """One slice of the configuration vector: a robot joint, a robot's floating root
    (``<robot>/root_joint``, pinocchio's planar or free-flyer configuration) or an
    object's free-flyer."""

    name: str  # robot-prefixed joint name, or '<object>' for an object
    kind: Literal["joint", "object", "root"]
    idx_q: int
    nq: int
    idx_v: int
    nv: int

    def variables(self) -> list[str]:
        """Names of the configuration variables of this slice, in order."""
        if self.kind == "object" or (self.kind == "root" and self.nq == 7):
            return [f"{self.name}/{c}" for c in ("x", "y", "z", "qx", "qy", "qz", "qw")]
        if self.kind == "root":
            return [f"{self.name}/{c}" for c in ("x", "y", "cos", "sin")]
        if self.nq == 1:
            return [self.name]
        return [f"{self.name}[{i}]" for i in range(self.nq)]

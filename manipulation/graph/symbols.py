"""Symbolic constraints: what a state or a transition of the graph requires, by name and
by the parameters the graph compiler chose, independently of how it is solved.

Names are HPP's, so that our graphs and HPP's dumps compare line by line:

===============================  =====================================  ======  ==========
descriptor                       name                                   rows    compared
===============================  =====================================  ======  ==========
:class:`Grasp`                   ``g grasps h``                         mask    f = 0
:class:`PreGrasp`                ``g pregrasps h``                      mask    f = 0
:class:`GraspComplement`         ``g grasps h/complement``              6-mask  f = f0
:class:`Placement`               ``place_o``                            5       f = 0
:class:`PrePlacement`            ``preplace_o``                         5       f = 0
:class:`PlacementComplement`     ``place_o/complement``                 3       f = f0
:class:`Fixed`                   ``fixed_o``                            6       f = f0
:class:`Balance`                 ``foot-pose f``, ``relative-com r``..  3-6     f = f(init)
===============================  =====================================  ======  ==========

A complement is *parameterizable*: its right-hand side f0 is read from the configuration
a path starts at, so it defines the leaf the path stays in (the object stays where it
lies; the object stays where it is in the gripper). ``graph/binding.py`` turns each
descriptor into a numerical constraint of ``manipulation.constraints``.
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import ClassVar, Union

Mask = tuple[bool, bool, bool, bool, bool, bool]  # rows tx ty tz rx ry rz of a relative pose
AXES = ("tx", "ty", "tz", "rx", "ry", "rz")


def mask_axes(mask: Mask) -> str:
    """``'tx ty tz rx ry rz'`` restricted to the rows ``mask`` keeps."""
    return " ".join(a for a, keep in zip(AXES, mask) if keep)


@dataclass(frozen=True)
class _GripperOnHandle:
    """A relative pose of a gripper and a handle, on the rows of ``mask``."""

    gripper: str
    handle: str
    mask: Mask

    @property
    def dim(self) -> int:
        return sum(self.mask)


@dataclass(frozen=True)
class Grasp(_GripperOnHandle):
    """The gripper frame on the handle frame, on the rows of the handle's ``mask``."""

    parameterizable: ClassVar[bool] = False

    @property
    def name(self) -> str:
        return f"{self.gripper} grasps {self.handle}"

    def describe(self) -> str:
        return f"{self.name} ({mask_axes(self.mask)})"


@dataclass(frozen=True)
class PreGrasp(_GripperOnHandle):
    """The grasp with the gripper backed off by ``clearance`` along the handle's approach
    axis (x): ``clearance`` = handle clearance + gripper clearance, as HPP."""

    clearance: float = 0.0
    parameterizable: ClassVar[bool] = False

    @property
    def name(self) -> str:
        return f"{self.gripper} pregrasps {self.handle}"

    def describe(self) -> str:
        return f"{self.name} ({mask_axes(self.mask)}, {self.clearance:g} m back)"


@dataclass(frozen=True)
class GraspComplement(_GripperOnHandle):
    """The rows a symmetric handle leaves free (``mask``: the free rows), held constant
    along a transfer path: the object does not turn in the gripper."""

    parameterizable: ClassVar[bool] = True

    @property
    def name(self) -> str:
        return f"{self.gripper} grasps {self.handle}/complement"

    def describe(self) -> str:
        return f"{self.name} ({mask_axes(self.mask)}, parameterizable)"


@dataclass(frozen=True)
class _ObjectOnSupports:
    """A contact of one of the object's ``surfaces`` with one of the ``supports``."""

    object: str
    surfaces: tuple[str, ...]  # the object's contact surfaces
    supports: tuple[str, ...]  # the environment surfaces it may lie on


@dataclass(frozen=True)
class Placement(_ObjectOnSupports):
    """The two polygons parallel, opposed, in contact, the object's centre over the
    support. 5 rows: height, 2 for the centre outside the polygon, 2 of tilt."""

    parameterizable: ClassVar[bool] = False
    dim: ClassVar[int] = 5

    @property
    def name(self) -> str:
        return f"place_{self.object}"

    def describe(self) -> str:
        return f"{self.name} ({' | '.join(self.surfaces)} on {' | '.join(self.supports)})"


@dataclass(frozen=True)
class PrePlacement(_ObjectOnSupports):
    """The placement lifted by ``distance`` along the support's normal."""

    distance: float = 0.0
    parameterizable: ClassVar[bool] = False
    dim: ClassVar[int] = 5

    @property
    def name(self) -> str:
        return f"preplace_{self.object}"

    def describe(self) -> str:
        return f"{self.name} ({self.distance:g} m above {' | '.join(self.supports)})"


@dataclass(frozen=True)
class PlacementComplement(_ObjectOnSupports):
    """What a placement leaves free, held constant along a transit path: the object's
    position on its support (2) and its yaw about the support's normal (1)."""

    parameterizable: ClassVar[bool] = True
    dim: ClassVar[int] = 3

    @property
    def name(self) -> str:
        return f"place_{self.object}/complement"

    def describe(self) -> str:
        return f"{self.name} (x, y, yaw on the support, parameterizable)"


@dataclass(frozen=True)
class Fixed:
    """An object that is not movable (``movable: false``): its pose held constant in every
    state, grasped or not (HPP's ``LockedJoint`` complement of an object that cannot be
    placed). Its leaf is its pose: the init's, or the measured one."""

    object: str
    parameterizable: ClassVar[bool] = True
    dim: ClassVar[int] = 6

    @property
    def name(self) -> str:
        return f"fixed_{self.object}"

    def describe(self) -> str:
        return f"{self.name} (pose held, parameterizable)"


@dataclass(frozen=True)
class Balance:
    """One constraint of a standing robot's quasi-static equilibrium (``robots.<r>.balance``),
    common to every state and transition, its value fixed at init as HPP's static
    stability:

    - ``foot-pose`` (6 rows): the foot keeps its initial world pose (``fixed_feet``);
    - ``foot-on-ground`` (3: height, 2 of tilt): the foot stays flat on its ground (``sliding_feet``);
    - ``feet-relative`` (3: x, y, yaw): a foot keeps its initial pose relative to the first;
    - ``relative-com`` (3): the centre of mass keeps its initial position in the first foot's frame;
    - ``com-in-support`` (one per polygon edge, <= 0): its ground projection stays in the support polygon.
    """

    robot: str
    kind: str
    frames: tuple[str, ...]  # the feet it relates
    dim: int
    parameterizable: ClassVar[bool] = False

    @property
    def name(self) -> str:
        # HPP's names: pose-<foot>, relative-com; one per foot, or one per robot
        return f"{self.kind} {self.robot}" if self.kind in ("relative-com", "com-in-support") else f"{self.kind} {self.frames[-1]}"

    def describe(self) -> str:
        return f"{self.name} ({self.dim} rows{', inequality' if self.kind == 'com-in-support' else ''}, balance)"


Constraint = Union[Grasp, PreGrasp, GraspComplement, Placement, PrePlacement, PlacementComplement, Fixed, Balance]

# the order constraints are listed in: what holds the object first, then where it lies
KIND_ORDER: dict[type, int] = {
    Grasp: 0, PreGrasp: 1, GraspComplement: 2, Placement: 3, PrePlacement: 4, PlacementComplement: 5, Fixed: 6, Balance: 7,
}


def constraint_record(c: Constraint) -> dict:
    """A JSON-ready description: ``name``, ``kind``, ``dim``, ``parameterizable`` and the
    descriptor's own fields."""
    out: dict = {"name": c.name, "kind": type(c).__name__, "dim": c.dim, "parameterizable": c.parameterizable}
    for key, value in vars(c).items():
        out[key] = list(value) if isinstance(value, tuple) else value
    return out

"""The problem language: pydantic models of everything a problem file may say.

A problem file is YAML. Every mapping is closed (unknown keys are errors), names are
mapping keys (so they are unique by construction; the loader rejects duplicate keys),
poses are ``{xyz: [x, y, z], rpy: [r, p, y]}`` or ``{xyz: ..., quat: [x, y, z, w]}``,
units are SI and angles radians.

Names are namespaced the way HPP does: a robot's joints and grippers are
``<robot>/<name>``, an object's handles and contact surfaces ``<object>/<name>``, an
environment body's contact surfaces ``<body>/<name>``.
"""

from __future__ import annotations

import math
import re
from typing import Annotated, Literal, Union

from pydantic import BaseModel, ConfigDict, Field, field_validator, model_validator

NAME_PATTERN = r"^[A-Za-z_][A-Za-z0-9_.-]*$"
Name = Annotated[str, Field(pattern=NAME_PATTERN)]
Vec3 = tuple[float, float, float]
PositiveFloat = Annotated[float, Field(gt=0)]
NonNegativeFloat = Annotated[float, Field(ge=0)]


class Closed(BaseModel):
    """Base of every model: unknown keys are errors, values are not coerced silently, and
    every number is finite (YAML's ``.nan`` and ``.inf`` are refused where they are written)."""

    model_config = ConfigDict(extra="forbid", frozen=True, allow_inf_nan=False)


class Pose(Closed):
    """A rigid placement: translation ``xyz`` and either ``rpy`` (roll, pitch, yaw about
    fixed x, y, z; R = Rz(y) Ry(p) Rx(r)) or ``quat`` (x, y, z, w; normalised on load)."""

    xyz: Vec3 = (0.0, 0.0, 0.0)
    rpy: Vec3 | None = None
    quat: tuple[float, float, float, float] | None = None

    @model_validator(mode="after")
    def _one_rotation(self) -> "Pose":
        if self.rpy is not None and self.quat is not None:
            raise ValueError("give either 'rpy' or 'quat', not both")
        if self.quat is not None and math.hypot(*self.quat) < 1e-9:
            raise ValueError(f"quaternion {list(self.quat)} has zero norm; write [0, 0, 0, 1] for no rotation")
        return self

    def quaternion(self) -> tuple[float, float, float, float]:
        """The rotation as a unit quaternion (x, y, z, w)."""
        if self.quat is not None:
            n = math.hypot(*self.quat)  # no overflow to inf for huge components
            return tuple(c / n for c in self.quat)  # type: ignore[return-value]
        r, p, y = self.rpy or (0.0, 0.0, 0.0)
        cr, sr = math.cos(r / 2), math.sin(r / 2)
        cp, sp = math.cos(p / 2), math.sin(p / 2)
        cy, sy = math.cos(y / 2), math.sin(y / 2)
        return (
            sr * cp * cy - cr * sp * sy,
            cr * sp * cy + sr * cp * sy,
            cr * cp * sy - sr * sp * cy,
            cr * cp * cy + sr * sp * sy,
        )


IDENTITY = Pose()


# ---------------------------------------------------------------- geometry
class Box(Closed):
    """An axis-aligned box centred on its frame."""

    type: Literal["box"]
    size: tuple[PositiveFloat, PositiveFloat, PositiveFloat] = Field(description="full extents along x, y, z (m)")


class Cylinder(Closed):
    """A cylinder centred on its frame, axis along z."""

    type: Literal["cylinder"]
    radius: PositiveFloat
    length: PositiveFloat


class Sphere(Closed):
    type: Literal["sphere"]
    radius: PositiveFloat


class Mesh(Closed):
    """A triangle mesh (STL, OBJ, DAE): a ``package://`` URI or a path relative to the problem file."""

    type: Literal["mesh"]
    file: str
    scale: Vec3 = (1.0, 1.0, 1.0)


Shape = Annotated[Union[Box, Cylinder, Sphere, Mesh], Field(discriminator="type")]


# ---------------------------------------------------------------- semantics
class FingerGrip(Closed):
    """A gripper that holds by closing finger joints (friction in simulation)."""

    joints: list[Name] = Field(min_length=1, description="finger joint names of the robot (without the robot prefix)")
    open: list[float] = Field(description="finger joint values when open, one per joint")
    closed: list[float] = Field(description="finger joint values when closed on the object, one per joint")

    @model_validator(mode="after")
    def _same_length(self) -> "FingerGrip":
        if not (len(self.joints) == len(self.open) == len(self.closed)):
            raise ValueError(
                f"'joints', 'open' and 'closed' must have the same length "
                f"(got {len(self.joints)}, {len(self.open)}, {len(self.closed)})"
            )
        return self


class Gripper(Closed):
    """A frame on a robot link that can hold a handle. Gripper frame = handle frame when grasped."""

    link: Name = Field(description="robot link (URDF name, without the robot prefix) the gripper is fixed to")
    pose: Pose = Field(default=IDENTITY, description="pose of the gripper frame in the link frame")
    clearance: NonNegativeFloat = Field(default=0.0, description="added to the handle's clearance for the pregrasp distance")
    hold: Literal["weld"] | FingerGrip = Field(
        default="weld", description="'weld' (rigid attachment in simulation) or finger joints with open/closed values"
    )


class Symmetry(Closed):
    """Which rotation a handle leaves free (e.g. a sphere's, or a cylinder's about its axis)."""

    free_rotation: Literal["x", "y", "z"] = Field(description="axis of the handle frame about which rotation is free")


class Handle(Closed):
    """A frame on an object that a gripper can align with. The approach axis is the handle frame's x axis
    (HPP's convention): the pregrasp puts the gripper at ``clearance`` along -x of the handle."""

    pose: Pose | None = Field(default=None, description="pose in the object frame; may be omitted when the object's SRDF declares the handle")
    clearance: NonNegativeFloat | None = Field(default=None, description="pregrasp distance (m); default 0.05 or the SRDF's")
    symmetry: Symmetry | None = None


class ContactSurface(Closed):
    """A convex planar polygon, vertices counter-clockwise seen from the side its normal points to.
    Object surfaces point out of the object (a box's bottom points down); environment surfaces up."""

    polygon: list[Vec3] | None = Field(default=None, min_length=3, description="vertices in the body frame (m)")
    support: bool = Field(default=True, description="an object's surface: whether other objects may be placed on it "
                                                    "(a stack); environment surfaces are always supports")
    rest: bool = Field(default=True, description="an object's surface: whether the object itself may be put down on it "
                                                 "(false for a face only others rest on, e.g. a cube's top in a tower)")


MARKER_DICTIONARY_SIZES = {
    "DICT_4X4_50": 50, "DICT_4X4_100": 100, "DICT_5X5_50": 50, "DICT_5X5_100": 100, "DICT_6X6_50": 50,
    "DICT_APRILTAG_16h5": 30, "DICT_APRILTAG_25h9": 35, "DICT_APRILTAG_36h11": 587,
}
"""How many markers each OpenCV dictionary holds (ids are 0 .. size - 1)."""


class Marker(Closed):
    """A fiducial marker printed on an object (or environment body) face."""

    dictionary: Literal[tuple(MARKER_DICTIONARY_SIZES)] = "DICT_4X4_50"  # type: ignore[valid-type]
    id: Annotated[int, Field(ge=0)] = Field(description="index in the dictionary, below its size")
    size: PositiveFloat = Field(description="side length of the black square (m)")
    pose: Pose = Field(description="marker frame in the body frame: z out of the face, x right, y up")

    @model_validator(mode="after")
    def _in_dictionary(self) -> "Marker":
        count = MARKER_DICTIONARY_SIZES[self.dictionary]
        if self.id >= count:
            raise ValueError(f"marker id {self.id} is not in {self.dictionary}, which holds ids 0 to {count - 1}; "
                             "pick an id below that or a larger dictionary")
        return self


class RootBounds(Closed):
    """Bounds of a floating root (HPP's ``setJointBounds`` on ``root_joint``), in the frame
    it moves in (``base``): [lower, upper] of its position, and of its yaw for a planar
    root. An axis not given takes the ``workspace`` bounds (yaw: a full turn)."""

    x: tuple[float, float] | None = None
    y: tuple[float, float] | None = None
    z: tuple[float, float] | None = Field(default=None, description="free-flyer roots only")
    yaw: tuple[float, float] | None = Field(default=None, description="planar roots only (rad)")

    @model_validator(mode="after")
    def _ordered(self) -> "RootBounds":
        for axis in ("x", "y", "z", "yaw"):
            b = getattr(self, axis)
            if b is not None and not b[0] < b[1]:
                raise ValueError(f"root_bounds.{axis}: lower {b[0]} must be below upper {b[1]}")
        return self


class RootVelocity(Closed):
    """Velocity limits of a floating root, on its body-frame twist."""

    linear: PositiveFloat = Field(default=0.5, description="m/s, each axis")
    angular: PositiveFloat = Field(default=1.0, description="rad/s, each axis")


class Balance(Closed):
    """Quasi-static equilibrium kept in every state and along every transition (HPP's
    static stability). ``fixed_feet``: each foot keeps its initial pose in the world;
    ``sliding_feet``: the feet stay flat on the ground they stand on at init and keep their
    relative pose (the robot may slide). ``com: relative``: the centre of mass keeps its
    initial position in the first foot's frame (HPP's relative-com);
    ``com: support_polygon``: its ground projection stays inside the feet's support
    polygon shrunk by ``margin`` (an inequality)."""

    feet: list[Name] = Field(min_length=1, description="links (URDF names) the robot stands on, e.g. its sole frames")
    mode: Literal["fixed_feet", "sliding_feet"] = "fixed_feet"
    com: Literal["relative", "support_polygon"] = "relative"
    margin: NonNegativeFloat = Field(default=0.02, description="support_polygon: how far inside the polygon the CoM's projection stays (m)")
    sole: tuple[PositiveFloat, PositiveFloat] | None = Field(
        default=None, description="length (x) and width (y) of each foot's sole, a rectangle centred on the foot frame; "
                                  "default: the foot link's collision geometry, seen from below")


class Robot(Closed):
    """A robot from a URDF (and optional SRDF). URIs: ``package://example-robot-data/...``,
    ``package://hpp_environments/...`` (resolved offline) or paths relative to the problem file."""

    urdf: str
    srdf: str | None = None
    base: Pose = Field(default=IDENTITY, description="pose of the robot's root link in the world")
    joint_limits: dict[Name, tuple[float, float]] = Field(default_factory=dict, description="joint -> [lower, upper] overrides")
    locked_joints: dict[Name, float] = Field(default_factory=dict, description="joint -> value held fixed everywhere")
    velocity_limits: dict[Name, PositiveFloat] = Field(default_factory=dict, description="joint -> max |velocity| overrides (rad/s or m/s)")
    root_joint: Literal["fixed", "planar", "freeflyer"] = Field(
        default="fixed", description="'fixed': the root link at 'base'; 'planar': it moves in the x-y plane of 'base' "
                                     "(x, y, yaw); 'freeflyer': it moves freely (its pose in init.roots)")
    root_bounds: RootBounds | None = Field(default=None, description="bounds of a floating root's position (and yaw)")
    root_velocity: RootVelocity = RootVelocity()
    balance: Balance | None = Field(default=None, description="quasi-static equilibrium of a standing robot")

    @field_validator("joint_limits")
    @classmethod
    def _ordered(cls, v: dict[str, tuple[float, float]]) -> dict[str, tuple[float, float]]:
        for j, (lo, hi) in v.items():
            if not lo < hi:
                raise ValueError(f"joint limit of '{j}': lower {lo} must be below upper {hi}")
        return v


class Body(Closed):
    """Geometry shared by objects and environment bodies: a primitive or mesh shape, or a URDF."""

    shape: Shape | None = None
    urdf: str | None = None
    srdf: str | None = None
    contact_surfaces: dict[Name, ContactSurface] = Field(default_factory=dict)
    markers: dict[Name, Marker] = Field(default_factory=dict)
    color: tuple[float, float, float, float] = (0.6, 0.6, 0.6, 1.0)

    @model_validator(mode="after")
    def _one_geometry(self) -> "Body":
        if (self.shape is None) == (self.urdf is None):
            raise ValueError("give exactly one of 'shape' or 'urdf'")
        if self.srdf is not None and self.urdf is None:
            raise ValueError("'srdf' needs 'urdf'")
        return self


class ObjectGripper(Closed):
    """A gripper carried by an object (a magnet, a snap fit, a peg): it grasps another
    object's handle as a robot gripper does, and holds it by a weld in simulation."""

    pose: Pose | None = Field(default=None, description="pose in the object frame; may be omitted when the object's SRDF declares the gripper")
    clearance: NonNegativeFloat | None = Field(default=None, description="added to the handle's clearance for the pregrasp distance; default 0 or the SRDF's")


class Object(Body):
    """A rigid object: a free-flyer in the composite robot."""

    mass: PositiveFloat = Field(default=0.1, description="kg, in simulation; given for an object from a URDF, it replaces "
                                                         "the URDF's mass (its inertia scaled alike)")
    handles: dict[Name, Handle] = Field(default_factory=dict)
    movable: bool = Field(
        default=True, description="false: the object keeps its init pose in every state (a part on a fixture): a grasp "
                                  "of one of its handles is a contact of the tool, never a carry; it needs no contact surface")
    grippers: dict[Name, ObjectGripper] = Field(default_factory=dict, description="grippers the object carries, '<object>/<name>'; SRDF <gripper> tags are read too")


class EnvironmentBody(Body):
    """A fixed body of the environment."""

    pose: Pose = IDENTITY


class Camera(Closed):
    """A pinhole camera, looking along +z of its frame (OpenCV convention: x right, y down)."""

    parent: str | None = Field(default=None, description="'<robot>/<link>' for an eye-in-hand camera; omitted: fixed in the world")
    pose: Pose = Field(description="camera frame in the parent (or world) frame")
    resolution: tuple[Annotated[int, Field(gt=0, le=8192)], Annotated[int, Field(gt=0, le=8192)]] = Field(
        default=(640, 480), description="width and height (pixels), at most 8192 each")
    fovy: Annotated[float, Field(gt=0, lt=math.pi)] = Field(default=0.785398, description="vertical field of view (rad)")
    rate: PositiveFloat = Field(default=30.0, description="frames per second")


def _regular_expression(v: str) -> str:
    """``v`` if it compiles as a regular expression (a rule's pattern)."""
    try:
        re.compile(v)
    except re.error as e:
        raise ValueError(f"not a regular expression: {e}") from None
    return v


class Rule(Closed):
    """Whether grippers matching ``gripper`` may grasp handles matching ``handle`` (full-match regular
    expressions). Rules are tried in order; the first that matches decides; no match means allowed."""

    gripper: str = ".*"
    handle: str = ".*"
    allow: bool = True

    @field_validator("gripper", "handle")
    @classmethod
    def _regex(cls, v: str) -> str:
        return _regular_expression(v)


class PlacementRule(Closed):
    """Whether objects matching ``object`` may be placed on the contact surfaces matching
    ``support`` ('<body>/<surface>'; full-match regular expressions). Tried in order, the
    first that matches decides; none: allowed (every contact surface of an object is a
    support unless its ``support`` flag is false)."""

    object: str
    support: str
    allow: bool = True

    @field_validator("object", "support")
    @classmethod
    def _regex(cls, v: str) -> str:
        return _regular_expression(v)


StatePattern = dict[str, str]
"""A set of grasps: gripper -> handle, both full-match regular expressions; a gripper no
key matches holds nothing (HPP's ``Rule(grippers, handles, link=True)`` with ``^$``)."""


class Workspace(Closed):
    """Bounds of the objects' positions (the translation part of their free-flyers)."""

    lower: Vec3 = (-1.0, -1.0, -0.2)
    upper: Vec3 = (1.0, 1.0, 1.5)

    @model_validator(mode="after")
    def _ordered(self) -> "Workspace":
        if not all(a < b for a, b in zip(self.lower, self.upper)):
            raise ValueError(f"workspace lower {list(self.lower)} must be below upper {list(self.upper)} on every axis")
        return self


class Init(Closed):
    """Start: each robot's joint values (a list in URDF order of the actuated joints, a mapping
    joint -> value, or the name of an SRDF group state) and each object's pose."""

    robots: dict[Name, list[float] | dict[Name, float] | str] = Field(default_factory=dict)
    objects: dict[Name, Pose] = Field(default_factory=dict)
    roots: dict[Name, Pose] = Field(default_factory=dict, description="robot -> world pose of its floating root link")


class Visit(Closed):
    """Handles a gripper (a tool) must visit, one after the other: approach to the
    handle's stand-off (the pregrasp), straight in along its x axis to the handle frame,
    dwell, straight back out."""

    gripper: str = Field(description="'<robot>/<gripper>': the tool")
    handles: str | list[str] = Field(description="a full-match regular expression on '<object>/<handle>' names "
                                                 "(matches in the problem's order), or a list of handle names (in that order)")

    @field_validator("handles")
    @classmethod
    def _pattern(cls, v: str | list[str]) -> str | list[str]:
        if isinstance(v, str):
            try:
                re.compile(v)
            except re.error as e:
                raise ValueError(f"not a regular expression: {e}") from None
        elif not v:
            raise ValueError("an empty list of handles: name at least one, or give a pattern")
        return v


class Goal(Closed):
    """Goal: object poses (required for every object that must move) and optionally robot
    joints; or a task: handles to ``visit`` (``docs/drilling.md``)."""

    objects: dict[Name, Pose] = Field(default_factory=dict)
    robots: dict[Name, list[float] | dict[Name, float] | str] = Field(default_factory=dict)
    roots: dict[Name, Pose] = Field(default_factory=dict, description="robot -> world pose of its floating root link")
    visit: list[Visit] = Field(default_factory=list, description="handles tools must visit (drilling, screwing, probing)")
    order: Literal["given", "shortest"] = Field(
        default="given", description="'given': the handles in the order written; 'shortest': the order of least "
                                     "estimated motion time (exact up to 10 handles, 2-opt beyond)")
    return_home: bool = Field(default=True, description="back to the init joints after the last visit")
    dwell_s: NonNegativeFloat = Field(default=1.0, description="time the tool stays at the bottom of each visit (s)")

    @model_validator(mode="after")
    def _task_or_poses(self) -> "Goal":
        if self.visit and self.objects:
            raise ValueError("give either object poses or 'visit', not both: a visit task leaves every object where it is")
        if self.visit and self.robots:
            raise ValueError("a visit task ends where 'return_home' says (the init joints, or after the last visit): "
                             "remove goal.robots")
        return self


class VisibilityRequirement(Closed):
    """Waypoints from which a camera must see a marker, so that the transition they start
    can be servoed on it: the planner rejects a waypoint configuration unless the marker's
    square lies in front of the camera and ``margin`` pixels inside its image, faces it
    (the angle between the marker's normal and the direction to the camera at most
    ``max_angle``), spans at least ``min_side`` pixels, and no collision geometry but that
    of the marker's own body cuts the frustum from the camera to the square.

    It applies to the waypoint states named in ``waypoints`` (``pregrasp``: the gripper at
    its clearance from the handle; ``preplace``: the object held above its placement) of
    the grasps of the object that carries the marker (of every object for a marker on an
    environment body), by the grippers of the robot that carries the camera (every gripper
    for a camera fixed in the world), whichever way a transition crosses them."""

    camera: Name = Field(description="a camera of 'cameras'")
    marker: str = Field(description="'<body>/<marker>': a marker of an object or environment body")
    max_angle: Annotated[float, Field(gt=0, le=math.pi / 2)] = Field(default=1.0, description="largest angle between the marker's normal and the direction to the camera (rad)")
    margin: NonNegativeFloat = Field(default=5.0, description="how far inside the image every corner must project (pixels)")
    min_side: NonNegativeFloat = Field(default=20.0, description="shortest side of the marker's image (pixels): farther, a detector cannot read it")
    waypoints: list[Literal["pregrasp", "preplace"]] = Field(default=["pregrasp"], min_length=1, description="waypoint states the requirement applies to")


class PlannerSettings(Closed):
    planner: Literal["sequence", "rrt"] = Field(default="sequence", description="default planner")
    timeout: PositiveFloat = Field(default=60.0, description="seconds")
    seed: int = 0
    error_threshold: PositiveFloat = Field(default=1e-4, description="constraint residual accepted by the projector")
    max_projection_iterations: Annotated[int, Field(gt=0)] = 40
    projection_step: PositiveFloat = Field(default=0.05, description="max distance between two projected samples of a path")
    collision_step: PositiveFloat = Field(default=0.005, description="max motion of any body point between two collision checks (m)")
    security_margin: NonNegativeFloat = Field(
        default=0.01, description="least distance (m) kept between bodies that move relative to each other along transit and "
                                  "transfer motions (none on approach, grasp, lift and release moves); 0 turns it off")
    leaf_planner: Literal["ompl", "builtin"] = Field(
        default="ompl", description="RRTConnect inside a leaf: OMPL's (its random numbers are seeded once per process: "
                                    "the same seed gives the same plan in a fresh process) or the built-in one (the same "
                                    "algorithm drawing from the plan's own generator: the same plan in any process)")
    shortcuts: bool = Field(
        default=True, description="shorten each path a planner searches inside a leaf by random shortcuts (part of the "
                                  "planning time; false returns the paths as found, as HPP's planner.solve() does, which "
                                  "leaves path optimization to a later step)")
    preplacement_distance: PositiveFloat = Field(default=0.05, description="height of the preplace waypoint above the surface (m)")
    default_clearance: PositiveFloat = Field(default=0.05, description="pregrasp distance of handles that give none (m)")
    max_velocity_scale: Annotated[float, Field(gt=0, le=1)] = Field(default=0.8, description="fraction of the joint velocity limits the plan may use (the rest is headroom for feedback)")
    max_acceleration: PositiveFloat = Field(default=2.0, description="joint acceleration limit (rad/s^2 or m/s^2)")
    visibility: list[VisibilityRequirement] = Field(default_factory=list, description="cameras that must see markers from waypoints (servoing)")


class ControllerSettings(Closed):
    rate: Annotated[float, Field(ge=100, le=2000)] = Field(default=500.0, description="control rate (Hz)")
    solver: Literal["hqp", "pinv"] = "hqp"
    transition_gain: PositiveFloat = 4.0
    posture_gain: PositiveFloat = 8.0
    standing_posture_gain: PositiveFloat = Field(default=1.0, description=(
        "posture gain of a robot that stands ('balance'): its posture moves its whole body over its feet, and an "
        "error that a segment's switch frees (after a grasp off the plan) must not throw its base about"))
    adaptive_gain: bool = True
    tolerance_position: PositiveFloat = 0.003
    tolerance_orientation: PositiveFloat = 0.03


class RecoverySettings(Closed):
    max_attempts: Annotated[int, Field(ge=1)] = Field(default=3, description="recoveries allowed in one run")
    planning_time: PositiveFloat = Field(default=10.0, description="time budget of each replanning (s)")
    observe_time: PositiveFloat = Field(default=3.0, description="how long the robot waits, still, for the cameras to "
                                                                   "see the objects before re-localizing (s)")


class ExecutionSettings(Closed):
    timestep: PositiveFloat = 0.002
    vision: bool = True
    marker_lost: Literal["hold", "model", "stop"] = Field(default="hold", description="what to do when a marker is not seen")
    hold_time: NonNegativeFloat = Field(default=0.5, description="how long the last estimate is kept when lost (s)")
    settle_time: NonNegativeFloat = 0.3
    recover: bool = Field(default=False, description="when a monitor sees the world leave the plan: re-localize on the "
                                                     "constraint graph, replan from there and go on (docs/recovery.md)")
    recovery: RecoverySettings = RecoverySettings()


class Problem(Closed):
    """A manipulation problem: robots, objects, environment, cameras, rules, init and goal."""

    name: Name | None = None
    robots: dict[Name, Robot] = Field(min_length=1)
    grippers: dict[str, Gripper] = Field(default_factory=dict, description="'<robot>/<name>' -> gripper; SRDF <gripper> tags are read too")
    objects: dict[Name, Object] = Field(default_factory=dict)
    environment: dict[Name, EnvironmentBody] = Field(default_factory=dict)
    cameras: dict[Name, Camera] = Field(default_factory=dict)
    rules: list[Rule | PlacementRule] = Field(default_factory=list, description="which gripper may grasp which handle ({gripper, handle, allow}), which object may lie on which surface ({object, support, allow})")
    states: list[StatePattern] | None = Field(default=None, description="when given, the only main states of the graph: each a mapping gripper -> handle (regular expressions); grippers it does not match hold nothing")
    workspace: Workspace = Workspace()
    init: Init = Init()
    goal: Goal = Goal()
    planner: PlannerSettings = PlannerSettings()
    controller: ControllerSettings = ControllerSettings()
    execution: ExecutionSettings = ExecutionSettings()

    @field_validator("grippers")
    @classmethod
    def _gripper_names(cls, v: dict[str, Gripper]) -> dict[str, Gripper]:
        for name in v:
            if name.count("/") != 1 or not all(re.match(NAME_PATTERN, part) for part in name.split("/")):
                raise ValueError(f"gripper name '{name}' must be '<robot>/<gripper>', e.g. 'panda/hand'")
        return v

    @model_validator(mode="after")
    def _unique_body_names(self) -> "Problem":
        seen: dict[str, str] = {}
        for kind, names in (("robot", self.robots), ("object", self.objects), ("environment body", self.environment)):
            for n in names:
                if n in seen:
                    raise ValueError(f"name '{n}' is given to a {seen[n]} and to an {kind}: names of robots, objects and environment bodies must be distinct; rename one")
                seen[n] = kind
        return self

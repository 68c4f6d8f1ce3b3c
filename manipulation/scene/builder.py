"""The composite scene: every robot at its base pose, one free-flyer per object, the fixed
environment, frames for every gripper, handle, contact surface, marker and camera, and
the coal collision model with the pairs that matter.

Configuration layout: robots in the order of the problem file (a floating root first,
``<robot>/root_joint``, see ``roots.py``; then their actuated joints in URDF order, locked
joints and finger joints removed), then one free-flyer per object (x y z qx qy qz qw).
A standing robot's feet and support polygon are checked at init (``balance.py``).
"""

from __future__ import annotations

import dataclasses

import difflib
import math
from dataclasses import dataclass, field

import coal
import numpy as np
import pinocchio as pin

from manipulation.errors import ProblemError
from manipulation.scene.frames import (
    CameraFrame,
    ContactSurface,
    FingerHold,
    GripperFrame,
    HandleFrame,
    LayoutEntry,
    MarkerFrame,
    ObjectInfo,
)
from manipulation.scene.stacking import check_object_grippers, check_stacks
from manipulation.spec import LoadedProblem
from manipulation.spec import models as m
from manipulation.spec.resources import allowed_root, package_dirs, resolve_uri, urdf_mesh_files
from manipulation.spec.srdf import Srdf, SrdfPose, parse_srdf
from manipulation.scene.balance import BalanceInfo, balance_infos, ignore_feet_on_their_ground
from manipulation.scene.roots import (
    RootFrame,
    bound_root,
    check_root_in_bounds,
    check_root_keys,
    root_configuration,
    root_joint_model,
)

QUATERNION_BOUND = 1.0001  # as HPP: quaternion components of free-flyers bounded by [-1, 1]


def se3(pose: m.Pose | SrdfPose) -> pin.SE3:
    """A pinocchio SE3 from a problem-file or SRDF pose."""
    qx, qy, qz, qw = pose.quaternion() if isinstance(pose, m.Pose) else pose.quat
    return pin.SE3(pin.Quaternion(qw, qx, qy, qz).normalized().matrix(), np.asarray(pose.xyz, dtype=float))


@dataclass(frozen=True)
class Scene:
    """The compiled scene. ``model``/``geom`` are the composite pinocchio model and its
    collision model; every named thing is a record with frame ids (``frames.py``)."""

    loaded: LoadedProblem
    model: pin.Model
    geom: pin.GeometryModel
    layout: tuple[LayoutEntry, ...]
    robots: dict[str, tuple[str, ...]]  # robot -> its joint names (prefixed) in the layout, its floating root first
    grippers: dict[str, GripperFrame]
    handles: dict[str, HandleFrame]
    surfaces: dict[str, ContactSurface]
    objects: dict[str, ObjectInfo]
    markers: dict[str, MarkerFrame]
    cameras: dict[str, CameraFrame]
    geometry_owner: tuple[str, ...]  # per geometry object: robot, object or environment body name
    owner_kind: dict[str, str]  # name -> 'robot' | 'object' | 'environment'
    locked: dict[str, float]  # joints removed from the model (locked or fingers), with their value
    q_init: np.ndarray
    q_goal: np.ndarray  # goal object poses; robots at their goal joints if given, else as in init
    goal_robots: tuple[str, ...]  # robots whose goal configuration is given
    goal_objects: tuple[str, ...]  # objects whose goal pose is given
    roots: dict[str, RootFrame] = field(default_factory=dict)  # robot -> its floating root (``roots.py``)
    goal_roots: tuple[str, ...] = ()  # robots whose goal root pose is given
    balance: dict[str, BalanceInfo] = field(default_factory=dict)  # standing robots (``balance.py``)

    def with_planner_settings(self, **updates) -> "Scene":
        """This scene with its problem's ``planner`` settings updated (e.g.
        ``security_margin=0.0``); the models are shared, nothing is rebuilt."""
        p = self.problem
        problem = p.model_copy(update={"planner": p.planner.model_copy(update=updates)})
        return dataclasses.replace(self, loaded=dataclasses.replace(self.loaded, problem=problem))

    @property
    def problem(self) -> m.Problem:
        return self.loaded.problem

    @property
    def goal_configures_robots(self) -> bool:
        """Whether the goal gives robot joints or root poses (else robots end anywhere)."""
        return bool(self.goal_robots or self.goal_roots)

    @property
    def nq(self) -> int:
        return self.model.nq

    @property
    def nv(self) -> int:
        return self.model.nv

    def variable_names(self) -> list[str]:
        return [v for e in self.layout for v in e.variables()]

    def object_pose(self, q: np.ndarray, obj: str) -> pin.SE3:
        o = self.objects[obj]
        return pin.XYZQUATToSE3(q[o.idx_q:o.idx_q + 7])

    def robot_slice(self) -> slice:
        """The robot joints occupy the configuration vector before the objects."""
        first_object = min((o.idx_q for o in self.objects.values()), default=self.nq)
        return slice(0, first_object)


# ------------------------------------------------------------------ robots
def _prefix_names(model: pin.Model, geom: pin.GeometryModel, prefix: str) -> None:
    for i in range(1, model.njoints):
        model.names[i] = prefix + model.names[i]
    for i in range(model.nframes):
        if model.frames[i].name != "universe":
            model.frames[i].name = prefix + model.frames[i].name
    for g in geom.geometryObjects:
        g.name = prefix + g.name


def _load_urdf(loaded: LoadedProblem, uri: str, where: tuple, root_joint: pin.JointModel | None = None):
    """The kinematic model and the collision geometry of a URDF."""
    path = resolve_uri(uri, loaded.directory, loaded.where(*where))
    urdf_mesh_files(path, allowed_root(uri, loaded.directory), loaded.where(*where))
    try:
        model = pin.buildModelFromUrdf(str(path)) if root_joint is None else pin.buildModelFromUrdf(str(path), root_joint)
        geom = pin.buildGeomFromUrdf(model, str(path), pin.COLLISION, package_dirs=package_dirs())
    except (ValueError, RuntimeError) as e:
        raise ProblemError(f"{loaded.where(*where)}: cannot load URDF '{uri}' ({str(e).splitlines()[0]}). Check that it is a valid URDF.") from None
    return path, model, geom


def _srdf(loaded: LoadedProblem, uri: str | None, where: tuple) -> tuple[Srdf, str | None]:
    if uri is None:
        return Srdf(), None
    path = resolve_uri(uri, loaded.directory, loaded.where(*where))
    return parse_srdf(path), str(path)


def _joint_id(model: pin.Model, name: str, robot: str, where: str) -> int:
    if not model.existJointName(name):
        names = [n for n in model.names[1:]]
        close = difflib.get_close_matches(name, names, n=1)
        hint = f" Did you mean '{close[0]}'?" if close else ""
        raise ProblemError(f"{where}: robot '{robot}' has no joint '{name}'.{hint} Its joints: {', '.join(names)}.")
    return model.getJointId(name)


def _link_frame(model: pin.Model, link: str, owner: str, where: str) -> int:
    if not model.existBodyName(link):
        bodies = [f.name for f in model.frames if f.type == pin.FrameType.BODY]
        close = difflib.get_close_matches(link, bodies, n=1)
        hint = f" Did you mean '{close[0].split('/', 1)[-1]}'?" if close else ""
        raise ProblemError(f"{where}: '{owner}' has no link '{link.split('/', 1)[-1]}'.{hint} Its links: {', '.join(b.split('/', 1)[-1] for b in bodies)}.")
    return model.getBodyId(link)


def _robot_q(model: pin.Model, robot: str, value, srdf: Srdf, joints: list[str], where: str) -> dict[str, float]:
    """Joint values of one robot from a list, a mapping or a group-state name."""
    short = [j.split("/", 1)[1] for j in joints]
    if isinstance(value, str):
        if value not in srdf.group_states:
            known = ", ".join(srdf.group_states) or "none"
            raise ProblemError(f"{where}: robot '{robot}' has no SRDF group state '{value}' (known: {known}).")
        values = {j: v for j, v in srdf.group_states[value].items() if j in short}
        missing = [j for j in short if j not in values]
        values.update({j: 0.0 for j in missing})
        return {f"{robot}/{j}": v for j, v in values.items()}
    if isinstance(value, list):
        if len(value) != len(short):
            raise ProblemError(
                f"{where}: robot '{robot}' needs {len(short)} joint values ({', '.join(short)}), found {len(value)}."
            )
        return {f"{robot}/{j}": float(v) for j, v in zip(short, value)}
    unknown = [j for j in value if j not in short]
    if unknown:
        close = difflib.get_close_matches(unknown[0], short, n=1)
        hint = f" Did you mean '{close[0]}'?" if close else ""
        raise ProblemError(f"{where}: robot '{robot}' has no joint '{unknown[0]}'.{hint}")
    return {f"{robot}/{j}": float(value.get(j, 0.0)) for j in short}


@dataclass
class _Builder:
    loaded: LoadedProblem
    model: pin.Model = field(default_factory=pin.Model)
    geom: pin.GeometryModel = field(default_factory=pin.GeometryModel)
    owners: list[str] = field(default_factory=list)
    self_pairs: set[tuple[str, str]] = field(default_factory=set)
    srdfs: dict[str, Srdf] = field(default_factory=dict)
    locked: dict[str, float] = field(default_factory=dict)

    @property
    def problem(self) -> m.Problem:
        return self.loaded.problem

    def append(self, model: pin.Model, geom: pin.GeometryModel, placement: pin.SE3, frame: int = 0) -> None:
        self.model, self.geom = pin.appendModel(self.model, model, self.geom, geom, frame, placement)
        # appendModel regroups the geometries by joint, so an index says nothing of the
        # owner; every geometry name starts with '<owner>/'
        self.owners = [g.name.split("/", 1)[0] for g in self.geom.geometryObjects]

    def add_robot(self, name: str, robot: m.Robot) -> None:
        root = root_joint_model(robot.root_joint)
        _, model, geom_c = _load_urdf(self.loaded, robot.urdf, ("robots", name, "urdf"), root)
        if root is not None:
            bound_root(model, robot, self.problem.workspace)
        srdf, srdf_path = _srdf(self.loaded, robot.srdf, ("robots", name, "srdf"))
        self.srdfs[name] = srdf
        geom_c.addAllCollisionPairs()
        if srdf_path:
            pin.removeCollisionPairs(model, geom_c, srdf_path)
        pairs = {tuple(sorted((geom_c.geometryObjects[p.first].name, geom_c.geometryObjects[p.second].name))) for p in geom_c.collisionPairs}
        self._apply_limits(model, name, robot)
        to_lock = dict(robot.locked_joints)
        for gname, g in self.problem.grippers.items():
            if gname.split("/")[0] == name and isinstance(g.hold, m.FingerGrip):
                to_lock.update(dict(zip(g.hold.joints, g.hold.open)))
        if to_lock:
            model, geom_c = self._reduce(model, geom_c, name, to_lock)
        _prefix_names(model, geom_c, f"{name}/")
        self.self_pairs |= {(f"{name}/{a}", f"{name}/{b}") for a, b in pairs}
        self.append(model, geom_c, se3(robot.base))

    def _apply_limits(self, model: pin.Model, name: str, robot: m.Robot) -> None:
        for j, (lo, hi) in robot.joint_limits.items():
            jid = _joint_id(model, j, name, self.loaded.where("robots", name, "joint_limits", j))
            iq = model.joints[jid].idx_q
            model.lowerPositionLimit[iq] = lo
            model.upperPositionLimit[iq] = hi
        for j, vmax in robot.velocity_limits.items():
            jid = _joint_id(model, j, name, self.loaded.where("robots", name, "velocity_limits", j))
            iv = model.joints[jid].idx_v
            model.velocityLimit[iv] = vmax
            # pinocchio 4 also keeps a lower bound and rejects a model whose lower bound exceeds
            # its upper one; its URDF parser stores the magnitude there, so keep that sign
            model.lowerVelocityLimit[iv] = math.copysign(vmax, model.lowerVelocityLimit[iv])

    def _reduce(self, model: pin.Model, geom: pin.GeometryModel, name: str, values: dict[str, float]):
        q_ref = pin.neutral(model)
        ids = []
        for j, v in values.items():
            jid = _joint_id(model, j, name, self.loaded.where("robots", name))
            iq, nq = model.joints[jid].idx_q, model.joints[jid].nq
            # a continuous joint's configuration is (cos, sin) of its angle
            q_ref[iq:iq + nq] = (math.cos(v), math.sin(v)) if nq == 2 else v
            ids.append(jid)
            self.locked[f"{name}/{j}"] = float(v)
        return pin.buildReducedModel(model, geom, ids, q_ref)

    def add_object(self, name: str, obj: m.Object) -> None:
        if obj.urdf is not None:
            _, model, geom = _load_urdf(self.loaded, obj.urdf, ("objects", name, "urdf"), pin.JointModelFreeFlyer())
            _prefix_names(model, geom, f"{name}/")
            model.names[1] = f"{name}/root_joint"
        else:
            model = pin.Model()
            j = model.addJoint(0, pin.JointModelFreeFlyer(), pin.SE3.Identity(), f"{name}/root_joint")
            model.appendBodyToJoint(j, _inertia(obj.shape, obj.mass), pin.SE3.Identity())
            jf = model.addJointFrame(j, 0)
            f = model.addBodyFrame(f"{name}/base_link", j, pin.SE3.Identity(), jf)
            geom = pin.GeometryModel()
            geom.addGeometryObject(pin.GeometryObject(f"{name}/shape", j, f, pin.SE3.Identity(), _coal_shape(obj.shape, self.loaded, ("objects", name, "shape"))))
        self._set_free_flyer_bounds(model)
        self.append(model, geom, pin.SE3.Identity())

    def _set_free_flyer_bounds(self, model: pin.Model) -> None:
        ws = self.problem.workspace
        model.lowerPositionLimit[:3] = ws.lower
        model.upperPositionLimit[:3] = ws.upper
        model.lowerPositionLimit[3:7] = -QUATERNION_BOUND
        model.upperPositionLimit[3:7] = QUATERNION_BOUND

    def add_environment(self, name: str, body: m.EnvironmentBody) -> None:
        pose = se3(body.pose)
        if body.urdf is not None:
            _, model, geom = _load_urdf(self.loaded, body.urdf, ("environment", name, "urdf"))
            _prefix_names(model, geom, f"{name}/")
            self.append(model, geom, pose)
        else:
            model = pin.Model()
            f = model.addFrame(pin.Frame(f"{name}/base_link", 0, 0, pin.SE3.Identity(), pin.FrameType.BODY))
            geom = pin.GeometryModel()
            geom.addGeometryObject(pin.GeometryObject(f"{name}/shape", 0, f, pin.SE3.Identity(), _coal_shape(body.shape, self.loaded, ("environment", name, "shape"))))
            self.append(model, geom, pose)


def _coal_shape(shape: m.Shape, loaded: LoadedProblem, where: tuple) -> coal.CollisionGeometry:
    if isinstance(shape, m.Box):
        return coal.Box(*shape.size)
    if isinstance(shape, m.Cylinder):
        return coal.Cylinder(shape.radius, shape.length)
    if isinstance(shape, m.Sphere):
        return coal.Sphere(shape.radius)
    path = resolve_uri(shape.file, loaded.directory, loaded.where(*where))
    try:
        return coal.MeshLoader().load(str(path), np.asarray(shape.scale))
    except Exception as e:  # coal raises plain exceptions from assimp
        raise ProblemError(f"{loaded.where(*where)}: cannot load mesh '{shape.file}' ({e}).") from None


def _inertia(shape: m.Shape, mass: float) -> pin.Inertia:
    if isinstance(shape, m.Box):
        return pin.Inertia.FromBox(mass, *shape.size)
    if isinstance(shape, m.Cylinder):
        return pin.Inertia.FromCylinder(mass, shape.radius, shape.length)
    if isinstance(shape, m.Sphere):
        return pin.Inertia.FromSphere(mass, shape.radius)
    return pin.Inertia.FromSphere(mass, 0.05)


# ------------------------------------------------------------------ frames
def _add_frame(model: pin.Model, name: str, parent_frame: int, placement: pin.SE3) -> int:
    """A new operational frame rigidly attached to ``parent_frame``."""
    parent = model.frames[parent_frame]
    return model.addFrame(pin.Frame(name, parent.parentJoint, parent_frame, parent.placement * placement, pin.FrameType.OP_FRAME))


def polygon_normal(vertices: np.ndarray) -> np.ndarray:
    """Newell's normal of a polygon (unnormalised; its norm is twice the area)."""
    v, w = vertices, np.roll(vertices, -1, axis=0)
    return np.array([
        np.sum((v[:, 1] - w[:, 1]) * (v[:, 2] + w[:, 2])),
        np.sum((v[:, 2] - w[:, 2]) * (v[:, 0] + w[:, 0])),
        np.sum((v[:, 0] - w[:, 0]) * (v[:, 1] + w[:, 1])),
    ])


def checked_polygon(points: list | tuple, where: str) -> tuple[np.ndarray, np.ndarray]:
    """Vertices and unit normal of a planar convex polygon; a located error otherwise."""
    v = np.asarray(points, dtype=float)
    n = polygon_normal(v)
    area = 0.5 * np.linalg.norm(n)
    if len(v) < 3 or area < 1e-8:
        raise ProblemError(f"{where}: degenerate contact polygon (area {area:.2g} m^2): give at least 3 vertices that span an area.")
    n = n / np.linalg.norm(n)
    off_plane = np.abs((v - v.mean(axis=0)) @ n).max()
    if off_plane > 1e-6:
        raise ProblemError(f"{where}: contact polygon is not planar (a vertex is {off_plane:.3g} m off its plane).")
    edges = np.roll(v, -1, axis=0) - v
    turns = np.cross(edges, np.roll(edges, -1, axis=0)) @ n
    if np.any(turns < -1e-12):
        bad = int(np.argmin(turns)) + 1
        raise ProblemError(
            f"{where}: contact polygon is not convex (it turns the other way at vertex {bad % len(v)}). "
            "Give the vertices of a convex polygon in counter-clockwise order about its normal, or split it into convex parts."
        )
    return v, n


def _add_grippers(b: _Builder) -> dict[str, GripperFrame]:
    out: dict[str, GripperFrame] = {}
    declared: dict[str, tuple[str, pin.SE3, float, object, str]] = {}
    for rname, srdf in b.srdfs.items():
        for g in srdf.grippers:
            declared[f"{rname}/{g.name}"] = (g.link, se3(g.pose), g.clearance, "weld", b.loaded.where("robots", rname, "srdf"))
    for gname, g in b.problem.grippers.items():
        hold = g.hold if g.hold == "weld" else FingerHold(
            tuple(f"{gname.split('/')[0]}/{j}" for j in g.hold.joints), tuple(g.hold.open), tuple(g.hold.closed))
        declared[gname] = (g.link, se3(g.pose), g.clearance, hold, b.loaded.where("grippers", gname, "link"))
    for gname, (link, pose, clearance, hold, where) in declared.items():
        robot = gname.split("/")[0]
        if robot in b.problem.objects:
            raise ProblemError(f"{where}: gripper '{gname}' is on object '{robot}': 'grippers' holds robot grippers only. "
                               f"Declare it under objects.{robot}.grippers.{gname.split('/', 1)[1]} (a 'pose' in the object "
                               "frame and a 'clearance'), or in the object's SRDF.")
        if robot not in b.problem.robots:
            raise ProblemError(f"{where}: gripper '{gname}' names robot '{robot}', which the problem does not declare (robots: {', '.join(b.problem.robots)}).")
        link_frame = _link_frame(b.model, f"{robot}/{link}", robot, where)
        fid = _add_frame(b.model, gname, link_frame, pose)
        out[gname] = GripperFrame(gname, robot, f"{robot}/{link}", fid, clearance, hold)  # type: ignore[arg-type]
    out.update(_add_object_grippers(b))
    return out


def _add_object_grippers(b: _Builder) -> dict[str, GripperFrame]:
    """The grippers objects carry (``objects.<o>.grippers`` and the object's SRDF
    ``<gripper>`` tags): frames on the object's body, holding by a weld."""
    out: dict[str, GripperFrame] = {}
    for oname, obj in b.problem.objects.items():
        srdf, _ = _srdf(b.loaded, obj.srdf, ("objects", oname, "srdf"))
        from_srdf = {g.name: g for g in srdf.grippers}
        for gname in list(obj.grippers) + [n for n in from_srdf if n not in obj.grippers]:
            g, s = obj.grippers.get(gname), from_srdf.get(gname)
            where = b.loaded.where("objects", oname, "grippers", gname)
            if (g is None or g.pose is None) and s is None:
                raise ProblemError(f"{where}: gripper '{oname}/{gname}' has no pose: give 'pose' (in the object frame), "
                                   "or declare it in the object's SRDF.")
            link = f"{oname}/{s.link}" if s is not None and (g is None or g.pose is None) else _body_frame_name(b.model, oname)
            link = link if b.model.existBodyName(link) else _body_frame_name(b.model, oname)
            pose = se3(g.pose) if g is not None and g.pose is not None else se3(s.pose)  # type: ignore[union-attr]
            clearance = g.clearance if g is not None and g.clearance is not None else (s.clearance if s is not None else 0.0)
            fid = _add_frame(b.model, f"{oname}/{gname}", b.model.getFrameId(link), pose)
            out[f"{oname}/{gname}"] = GripperFrame(f"{oname}/{gname}", oname, link, fid, clearance, "weld", on_object=True)
    return out


def _mask(handle: m.Handle | None, srdf_mask: tuple[bool, ...]) -> tuple[bool, bool, bool, bool, bool, bool]:
    if handle is not None and handle.symmetry is not None:
        axis = "xyz".index(handle.symmetry.free_rotation)
        return tuple(i != 3 + axis for i in range(6))  # type: ignore[return-value]
    return tuple(srdf_mask)  # type: ignore[return-value]


def _add_handles(b: _Builder) -> dict[str, HandleFrame]:
    out: dict[str, HandleFrame] = {}
    default_clearance = b.problem.planner.default_clearance
    for oname, obj in b.problem.objects.items():
        srdf, _ = _srdf(b.loaded, obj.srdf, ("objects", oname, "srdf"))
        from_srdf = {h.name: h for h in srdf.handles}
        names = list(obj.handles) or list(from_srdf)
        for hname in names:
            h = obj.handles.get(hname)
            s = from_srdf.get(hname)
            where = b.loaded.where("objects", oname, "handles", hname)
            if (h is None or h.pose is None) and s is None:
                raise ProblemError(f"{where}: handle '{oname}/{hname}' has no pose: give 'pose', or declare it in the object's SRDF.")
            link = f"{oname}/{s.link}" if s is not None and (h is None or h.pose is None) else f"{oname}/base_link"
            link = link if b.model.existBodyName(link) else _body_frame_name(b.model, oname)
            link_frame = b.model.getFrameId(link)
            pose = se3(h.pose) if h is not None and h.pose is not None else se3(s.pose)  # type: ignore[union-attr]
            clearance = (h.clearance if h is not None and h.clearance is not None else (s.clearance if s is not None else default_clearance))
            fid = _add_frame(b.model, f"{oname}/{hname}", link_frame, pose)
            frame = b.model.frames[fid]
            out[f"{oname}/{hname}"] = HandleFrame(f"{oname}/{hname}", oname, fid, frame.placement, clearance,
                                                  _mask(h, s.mask if s is not None else (True,) * 6))
    return out


def _add_surfaces(b: _Builder) -> dict[str, ContactSurface]:
    out: dict[str, ContactSurface] = {}
    bodies: list[tuple[str, m.Body, bool]] = [(n, o, True) for n, o in b.problem.objects.items()]
    bodies += [(n, e, False) for n, e in b.problem.environment.items()]
    for bname, body, on_object in bodies:
        srdf, _ = _srdf(b.loaded, body.srdf, (("objects" if on_object else "environment"), bname, "srdf"))
        polygons: dict[str, tuple[str, tuple]] = {}
        for c in srdf.contacts:
            for k, poly in enumerate(c.polygons):
                polygons[c.name if k == 0 else f"{c.name}.{k}"] = (c.link, poly)
        base_link = _body_frame_name(b.model, bname)
        for sname, s in body.contact_surfaces.items():
            if s.polygon is None:
                if sname not in polygons:
                    raise ProblemError(f"{b.loaded.where('objects' if on_object else 'environment', bname, 'contact_surfaces', sname)}: contact surface '{bname}/{sname}' has no polygon: give 'polygon', or declare it in the SRDF.")
                continue
            polygons[sname] = ("", tuple(s.polygon))
        if body.contact_surfaces:
            polygons = {k: v for k, v in polygons.items() if k in body.contact_surfaces}
        for sname, (link, poly) in polygons.items():
            where = b.loaded.where("objects" if on_object else "environment", bname, "contact_surfaces", sname)
            vertices, normal = checked_polygon(poly, f"{where}: contact surface '{bname}/{sname}'")
            _check_outward(body, vertices, normal, f"{where}: contact surface '{bname}/{sname}'")
            frame_name = f"{bname}/{link}" if link and b.model.existFrame(f"{bname}/{link}") else base_link
            fid = b.model.getFrameId(frame_name)
            out[f"{bname}/{sname}"] = ContactSurface(f"{bname}/{sname}", bname, on_object, fid, b.model.frames[fid].parentJoint, vertices, normal)
    return out


ON_SHAPE_TOLERANCE = 0.005
"""How far (m) outside a primitive shape a polygon's centroid may be and still count as
on it (surfaces sit a millimetre above a solid top)."""


def _on_shape(shape: m.Shape, point: np.ndarray) -> bool:
    """Whether ``point`` (in the shape's frame) is within :data:`ON_SHAPE_TOLERANCE` of
    the primitive shape."""
    t = ON_SHAPE_TOLERANCE
    if isinstance(shape, m.Box):
        return bool(np.all(np.abs(point) <= np.asarray(shape.size) / 2 + t))
    if isinstance(shape, m.Cylinder):
        return bool(np.hypot(point[0], point[1]) <= shape.radius + t and abs(point[2]) <= shape.length / 2 + t)
    return bool(np.linalg.norm(point) <= shape.radius + t)


def _check_outward(body: m.Body, vertices: np.ndarray, normal: np.ndarray, where: str) -> None:
    """A surface on a primitive shape (convex, centred on its frame) faces away from the
    centre: ``centroid . normal >= 0``. Clockwise vertices flip the normal into the shape.
    A polygon away from the shape (a ledge beside it) may face either way."""
    if not isinstance(body.shape, (m.Box, m.Cylinder, m.Sphere)):
        return  # a mesh or URDF body may be concave: its surfaces may face its origin
    centroid = vertices.mean(axis=0)
    if _on_shape(body.shape, centroid) and centroid @ normal < -1e-9:
        raise ProblemError(
            f"{where}: the polygon's normal {np.round(normal, 3).tolist()} points into the {body.shape.type}: its vertices are "
            "clockwise seen from outside. List them counter-clockwise seen from the side the surface faces (reverse the list).")


def _body_frame_name(model: pin.Model, body: str) -> str:
    for name in (f"{body}/base_link", f"{body}/root_joint"):
        if model.existFrame(name):
            return name
    for f in model.frames:
        if f.name.startswith(f"{body}/") and f.type == pin.FrameType.BODY:
            return f.name
    raise ProblemError(f"body '{body}' has no link frame")  # unreachable for a loaded body


def _add_markers(b: _Builder) -> dict[str, MarkerFrame]:
    out: dict[str, MarkerFrame] = {}
    bodies = list(b.problem.objects.items()) + list(b.problem.environment.items())
    for bname, body in bodies:
        for mname, mk in body.markers.items():
            # a frame name of its own: pinocchio's addFrame returns the existing frame when a
            # handle of the same name ('box/top') was added first
            fid = _add_frame(b.model, f"marker/{bname}/{mname}", b.model.getFrameId(_body_frame_name(b.model, bname)), se3(mk.pose))
            out[f"{bname}/{mname}"] = MarkerFrame(f"{bname}/{mname}", bname, fid, mk.dictionary, mk.id, mk.size)
    return out


def _add_cameras(b: _Builder) -> dict[str, CameraFrame]:
    out: dict[str, CameraFrame] = {}
    for cname, cam in b.problem.cameras.items():
        where = b.loaded.where("cameras", cname, "parent")
        if cam.parent is None:
            parent = 0
        else:
            robot, _, link = cam.parent.partition("/")
            if robot not in b.problem.robots or not link:
                raise ProblemError(f"{where}: camera parent '{cam.parent}' must be '<robot>/<link>' with a declared robot ({', '.join(b.problem.robots)}).")
            parent = _link_frame(b.model, cam.parent, robot, where)
        fid = _add_frame(b.model, f"camera/{cname}", parent, se3(cam.pose))
        out[cname] = CameraFrame(cname, fid, cam.parent, tuple(cam.resolution), cam.fovy, cam.rate)  # type: ignore[arg-type]
    return out


def _check_visibility(b: _Builder, markers: dict[str, MarkerFrame], cameras: dict[str, CameraFrame]) -> None:
    """The cameras and markers that the planner's visibility requirements name exist."""
    for i, req in enumerate(b.problem.planner.visibility):
        for key, name, known in (("camera", req.camera, cameras), ("marker", req.marker, markers)):
            if name not in known:
                close = difflib.get_close_matches(name, list(known), n=1)
                hint = f" Did you mean '{close[0]}'?" if close else ""
                declare = "under 'cameras'" if key == "camera" else "under 'markers' of an object or environment body"
                raise ProblemError(f"{b.loaded.where('planner', 'visibility', i, key)}: planner.visibility names {key} '{name}', "
                                   f"which the problem does not declare.{hint} Known {key}s: {', '.join(known) or 'none'}; "
                                   f"declare it {declare}.")


# ------------------------------------------------------------------ collision pairs
def _add_collision_pairs(b: _Builder, kinds: dict[str, str]) -> None:
    """Robot self-collision (the URDF's pairs minus the SRDF's disabled ones) and every
    pair between different bodies, except environment-environment."""
    geom = b.geom
    geom.removeAllCollisionPairs()
    names = [g.name for g in geom.geometryObjects]
    for i in range(len(names)):
        for j in range(i + 1, len(names)):
            oi, oj = b.owners[i], b.owners[j]
            if oi == oj:
                keep = kinds[oi] == "robot" and tuple(sorted((names[i], names[j]))) in b.self_pairs
            else:
                keep = not (kinds[oi] == "environment" and kinds[oj] == "environment")
            if keep:
                geom.addCollisionPair(pin.CollisionPair(i, j))


def _drop_rigid_self_pairs(b: _Builder) -> None:
    """Remove a robot's self-collision pairs between two geometries on one moving joint
    (links merged by locked joints, e.g. a hand's finger links): their relative pose never
    changes, so the pair is free forever when free at init (a pair that collides there is
    refused at init anyway), and convex hulls of such neighbours may overlap for nothing,
    which would keep the planners off the faster hulls."""
    geom = b.geom
    objs = geom.geometryObjects
    pairs = [(p.first, p.second) for p in geom.collisionPairs
             if not (objs[p.first].parentJoint == objs[p.second].parentJoint != 0 and b.owners[p.first] == b.owners[p.second])]
    if len(pairs) == len(geom.collisionPairs):
        return
    geom.removeAllCollisionPairs()
    for first, second in pairs:
        geom.addCollisionPair(pin.CollisionPair(first, second))


# ------------------------------------------------------------------ layout
def _layout(model: pin.Model, objects: dict[str, ObjectInfo], roots: dict[str, RootFrame]) -> tuple[LayoutEntry, ...]:
    by_joint = {o.joint_id: o for o in objects.values()}
    root_joints = {r.joint_id for r in roots.values()}
    entries = []
    for jid in range(1, model.njoints):
        j = model.joints[jid]
        if jid in by_joint:
            entries.append(LayoutEntry(by_joint[jid].name, "object", j.idx_q, j.nq, j.idx_v, j.nv))
        elif jid in root_joints:
            entries.append(LayoutEntry(model.names[jid], "root", j.idx_q, j.nq, j.idx_v, j.nv))
        else:
            entries.append(LayoutEntry(model.names[jid], "joint", j.idx_q, j.nq, j.idx_v, j.nv))
    return tuple(sorted(entries, key=lambda e: e.idx_q))


def build_scene(loaded: LoadedProblem) -> Scene:
    """Compile a validated problem into the composite scene."""
    check_root_keys(loaded.problem, loaded.where)
    b = _Builder(loaded)
    kinds: dict[str, str] = {}
    for name, robot in loaded.problem.robots.items():
        b.add_robot(name, robot)
        kinds[name] = "robot"
    for name, obj in loaded.problem.objects.items():
        b.add_object(name, obj)
        kinds[name] = "object"
    for name, body in loaded.problem.environment.items():
        b.add_environment(name, body)
        kinds[name] = "environment"
    objects = {}
    for name, obj in loaded.problem.objects.items():
        jid = b.model.getJointId(f"{name}/root_joint")
        j = b.model.joints[jid]
        objects[name] = ObjectInfo(name, jid, j.idx_q, j.idx_v, b.model.getFrameId(_body_frame_name(b.model, name)), obj.mass)
    grippers = _add_grippers(b)
    handles = _add_handles(b)
    surfaces = _add_surfaces(b)
    markers = _add_markers(b)
    cameras = _add_cameras(b)
    _check_visibility(b, markers, cameras)
    _add_collision_pairs(b, kinds)
    _drop_rigid_self_pairs(b)
    for go in b.geom.geometryObjects:
        # coal leaves a primitive's bounding sphere unset (radius -1) until asked
        go.geometry.computeLocalAABB()
    roots = _roots(b)
    layout = _layout(b.model, objects, roots)
    robots = {r: tuple(e.name for e in layout if e.kind in ("joint", "root") and e.name.startswith(f"{r}/")) for r in loaded.problem.robots}
    q_init = _configuration(b, robots, loaded.problem.init.robots, loaded.problem.init.objects, None, "init")
    _place_roots(b, roots, q_init, loaded.problem.init.roots, "init")
    q_goal = _configuration(b, robots, loaded.problem.goal.robots, loaded.problem.goal.objects, q_init, "goal")
    _place_roots(b, roots, q_goal, loaded.problem.goal.roots, "goal")
    scene = Scene(loaded, b.model, b.geom, layout, robots, grippers, handles, surfaces, objects, markers, cameras,
                  tuple(b.owners), kinds, dict(b.locked), q_init, q_goal,
                  tuple(loaded.problem.goal.robots), tuple(loaded.problem.goal.objects),
                  roots, tuple(loaded.problem.goal.roots))
    check_object_grippers(scene)
    check_stacks(scene)
    if not any(r.balance for r in loaded.problem.robots.values()):
        return scene
    scene = dataclasses.replace(scene, balance=balance_infos(scene, q_init))
    ignore_feet_on_their_ground(scene)
    return scene


def _roots(b: _Builder) -> dict[str, RootFrame]:
    """The floating roots of the composite model, by robot."""
    out = {}
    for rname, robot in b.problem.robots.items():
        if robot.root_joint == "fixed":
            continue
        jid = b.model.getJointId(f"{rname}/root_joint")
        j = b.model.joints[jid]
        yaw = robot.root_bounds.yaw if robot.root_bounds is not None and robot.root_bounds.yaw is not None else (-math.pi, math.pi)
        out[rname] = RootFrame(rname, robot.root_joint, jid, j.idx_q, j.nq, j.idx_v, j.nv, tuple(yaw))
    return out


def _place_roots(b: _Builder, roots: dict[str, RootFrame], q: np.ndarray, poses: dict[str, m.Pose], which: str) -> None:
    """Write the root poses of ``init``/``goal`` into ``q`` (checked against the bounds)."""
    for rname, pose in poses.items():
        root = roots[rname]
        where = b.loaded.where(which, "roots", rname)
        q[root.idx_q:root.idx_q + root.nq] = root_configuration(root, se3(b.problem.robots[rname].base), se3(pose), where)
        check_root_in_bounds(b.model, root, q, where, which)


def _configuration(b: _Builder, robots: dict[str, tuple[str, ...]], robot_values: dict, object_poses: dict,
                   default: np.ndarray | None, which: str) -> np.ndarray:
    """The composite configuration of the init (every robot and object required) or the
    goal (what is not given is taken from ``default``)."""
    model = b.model
    q = pin.neutral(model) if default is None else default.copy()
    for rname in robot_values:
        if rname not in robots:
            raise ProblemError(f"{b.loaded.where(which, 'robots', rname)}: {which} names robot '{rname}', which the problem does not declare (robots: {', '.join(robots)}).")
    for rname, joints in robots.items():
        actuated = [j for j in joints if j != f"{rname}/root_joint"]
        if rname not in robot_values:
            if default is None and actuated:
                raise ProblemError(f"{b.loaded.where(which)}: {which}.robots has no joint values for robot '{rname}'. Add '{rname}: [{', '.join('0' for _ in actuated)}]' (joints {', '.join(j.split('/', 1)[1] for j in actuated)}).")
            continue
        where = b.loaded.where(which, "robots", rname)
        values = _robot_q(model, rname, robot_values[rname], b.srdfs[rname], actuated, where)
        for jname, v in values.items():
            jid = model.getJointId(jname)
            iq = model.joints[jid].idx_q
            if model.joints[jid].nq == 2:  # a continuous joint: (cos, sin) of the angle given
                q[iq:iq + 2] = (math.cos(v), math.sin(v))
                continue
            lo, hi = model.lowerPositionLimit[iq], model.upperPositionLimit[iq]
            if not lo - 1e-9 <= v <= hi + 1e-9:
                raise ProblemError(f"{where}: {which} value {v:g} of joint '{jname}' is outside its limits [{lo:g}, {hi:g}]. Change the value or widen robots.{rname}.joint_limits.")
            q[iq] = v
    for oname in object_poses:
        if oname not in b.problem.objects:
            raise ProblemError(f"{b.loaded.where(which, 'objects', oname)}: {which} names object '{oname}', which the problem does not declare (objects: {', '.join(b.problem.objects) or 'none'}).")
    for oname in b.problem.objects:
        if oname not in object_poses:
            if default is None:
                raise ProblemError(f"{b.loaded.where(which)}: {which}.objects has no pose for object '{oname}'. Add '{oname}: {{xyz: [x, y, z]}}'.")
            continue
        pose = object_poses[oname]
        idx = model.joints[model.getJointId(f"{oname}/root_joint")].idx_q
        q[idx:idx + 3] = pose.xyz
        q[idx + 3:idx + 7] = pose.quaternion()
        lo, hi = model.lowerPositionLimit[idx:idx + 3], model.upperPositionLimit[idx:idx + 3]
        if np.any(q[idx:idx + 3] < lo) or np.any(q[idx:idx + 3] > hi):
            raise ProblemError(f"{b.loaded.where(which, 'objects', oname)}: {which} position of '{oname}' {list(pose.xyz)} is outside the workspace {list(lo)} .. {list(hi)}. Move it or widen 'workspace'.")
    return q

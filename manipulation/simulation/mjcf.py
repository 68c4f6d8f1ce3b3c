"""The MuJoCo model of a scene, generated through MjSpec from the same problem file.

What the model holds, and why:

* every robot from its URDF (``urdf.py``), at its base pose, with the joint limits of the
  scene (the problem's overrides included), gravity compensation on every link, and per
  joint a position servo and a velocity servo (``force = kp (q* - q) + kv (v* - v)``),
  so a kinematic controller can send a joint reference and its feed-forward velocity;
  joints the scene locks are held by joint equalities at their value;
* the finger joints of ``fingers`` grippers with their own position servos, driven past
  the ``closed`` values so that closing squeezes with ``GRIP_FORCE``;
* each object as a free body with the scene's geometry and mass; its geoms carry the
  contact parameters of grasping (elliptic cones, torsional and rolling friction, stiff
  contacts) with priority over the parts they touch;
* environment bodies static, as their collision geometry says; under each of their
  contact polygons a thin solid support whose top face is the polygon (``_add_supports``):
  a contact surface is where objects rest, by definition of the problem, and a collision
  model may keep its solid below it (HPP's ground.urdf: 1 cm, so that a placed object is
  not in collision), where an object would fall short of its placement;
* cameras as declared; markers as thin visual plates;
* one inactive weld per ``weld`` gripper and handle, activated at grasp (``simulator.py``
  sets its relative pose first, so activation does not pull the object); an object's
  gripper (a magnet) holds by such a weld too, between the two objects' bodies;
* no support under an object's contact polygons: an object stacked on another rests on
  it by the real contact of their geometries (the polygon of a cube's top is its face),
  so that a stack can topple, slide or be knocked over as it would; a support solid
  would also follow the lower object and hold the upper one where its geometry is not;
* a foot on an object whose contact polygon lies beyond its geometry (hpp_benchmark's
  construction set places a 1 cm thick cylinder and a 4 cm sphere 2.5 cm above their
  polygons): the solid between the polygon and the geometry, on the object's body
  (``_add_feet``), so that the object rests where the problem says it does instead of
  falling short of its placement; a polygon on the geometry (a cube's bottom) has none.

Contact filtering: robots do not collide with themselves or each other (the planner
checks that), everything else does: robot (type 1, affinity 2), object (2, 3),
environment (10, 1). Supports touch objects only (4, 2), feet the environment and the
supports only (0, 12): the planner's collision model has neither, so a robot passing
between a polygon and the solid below it, or a sphere brought to a magnet across where a
foot would be, is free there and must be free here.
"""

from __future__ import annotations

import os
from dataclasses import dataclass, field, replace

os.environ.setdefault("MUJOCO_GL", "egl")

import mujoco  # noqa: E402
import numpy as np  # noqa: E402
import pinocchio as pin  # noqa: E402

from manipulation.errors import ProblemError  # noqa: E402
from manipulation.scene import Scene  # noqa: E402
from manipulation.scene.builder import se3  # noqa: E402
from manipulation.scene.frames import ContactSurface, FingerHold  # noqa: E402
from manipulation.spec import models as m  # noqa: E402
from manipulation.spec.resources import allowed_root, resolve_uri  # noqa: E402
from manipulation.simulation.meshes import mujoco_mesh  # noqa: E402
from manipulation.simulation.layout import ConfigurationMap, configuration_map, free_joint_name, root_joint_names  # noqa: E402
from manipulation.simulation.urdf import urdf_spec  # noqa: E402
from manipulation.vision.markers import marker_plate  # noqa: E402

ROBOT_CONTACT = (1, 2)  # contype, conaffinity
OBJECT_CONTACT = (2, 3)
ENVIRONMENT_CONTACT = (2 | 8, 1)  # type 8: what feet touch besides supports
SUPPORT_CONTACT = (4, 2)  # objects (affinity 3) touch it, feet (affinity 12) too; robots (type 1, affinity 2) do not
FOOT_CONTACT = (0, 4 | 8)  # the environment (type 10) and supports (4) touch it; robots (1) and objects (2) do not
FOOT_MIN_GAP = 1e-3  # m between a polygon and its object's geometry below which no foot is needed
FOOT_OVERLAP = 1e-3  # m a foot reaches into its object's geometry (one body: they never collide)
SUPPORT_THICKNESS = 0.005  # m behind each environment contact polygon
SUPPORT_GROUP = 3  # a geom group the renderers leave out: the supports are not in the images
MARKER_GROUP = 1  # marker plates: drawn by the default visual options
# sliding, torsional and rolling friction (condim 6): without rolling friction a released
# sphere keeps the spin it left the gripper with and rolls on for ever (ur3_spheres:
# 0.2 mm/s, 3 mm and 9 degrees off by its next grasp); 0.1 mm of rolling friction still lets
# it roll for seconds (MuJoCo's friction is soft), 1 mm stops it within a second
OBJECT_CONDIM = 6
OBJECT_FRICTION = (1.0, 0.005, 0.001)  # sliding, torsional (m), rolling (m)
OBJECT_SOLREF = (0.01, 1.0)  # time constant (s), damping ratio
OBJECT_SOLIMP = (0.95, 0.99, 0.001, 0.5, 2.0)
WELD_SOLREF = (0.01, 1.0)
SOLE_SOLREF = (0.005, 1.0)  # stiffer than objects': a sole carries the robot's weight
SOLE_FRICTION = (1.0, 0.01, 0.0001)  # sliding, torsional (condim 4: a sole resists turning on the floor)
ARMATURE = 0.1  # kg m^2 (or kg) of every arm joint: geared motors' reflected inertia, which also steadies light wrists
FINGER_ARMATURE = 0.01
SERVO_BANDWIDTH = 60.0  # rad/s of the joint servos, critically damped
STANDING_BANDWIDTH = 25.0  # rad/s of a standing robot's leg servos, on the body they carry (torque-limited by the URDF)
GRIP_FORCE = 20.0  # N (or N m) per finger when closed on an object
GRIP_SQUEEZE = 0.01  # how far past 'closed' the finger servo aims (m or rad)
PLATE_THICKNESS = 0.0001  # marker plates stand 0.05 mm out of their face, centred on the marker frame (0.2 mm was a 0.2 mm depth error of a localization)
DEFAULT_OFFSCREEN = (640, 480)


@dataclass(frozen=True)
class JointServo:
    """The two actuators of a configuration joint: position and velocity servo."""

    joint: str
    position: int
    velocity: int
    inertia: float = 0.0  # what its gains are tuned on (kg m^2 or kg) with no payload
    bandwidth: float = 0.0  # rad/s: kp = inertia bandwidth^2, kv = 2 inertia bandwidth


@dataclass(frozen=True)
class FingerServo:
    """The finger actuators of a ``fingers`` gripper and their targets when open and closed."""

    gripper: str
    actuators: tuple[int, ...]
    open: tuple[float, ...]
    closed: tuple[float, ...]  # the squeezing targets, past the problem's 'closed' values


@dataclass(frozen=True)
class MujocoScene:
    """The compiled MuJoCo model of a scene, and the ids of everything named in it."""

    model: mujoco.MjModel
    layout: ConfigurationMap
    qpos_init: np.ndarray  # the scene's init, fingers open, locked joints at their value
    servos: tuple[JointServo, ...]  # in the order of the robot joints of our layout
    fingers: dict[str, FingerServo]
    gripper_sites: dict[str, int]
    gripper_bodies: dict[str, int]  # the link body each gripper is fixed to
    handle_sites: dict[str, int]
    object_bodies: dict[str, int]
    camera_ids: dict[str, int]
    marker_geoms: dict[str, int]
    welds: dict[tuple[str, str], int]  # (gripper, handle) -> equality id
    supports: dict[str, int] = field(default_factory=dict)  # environment contact surface -> its support geom
    fixtures: dict[str, int] = field(default_factory=dict)  # object that is not movable -> its weld to the world
    # equality id of a weld -> its contact exclusions (id, signature when on)
    weld_exclusions: dict[int, tuple[tuple[int, int], ...]] = field(default_factory=dict)


# ------------------------------------------------------------------ helpers
def _pos_quat(M: pin.SE3) -> tuple[np.ndarray, np.ndarray]:
    """Translation and MuJoCo quaternion (w x y z) of a placement."""
    x, y, z, w = pin.Quaternion(M.rotation).coeffs()
    return M.translation.copy(), np.array([w, x, y, z])


def _place(element, M: pin.SE3) -> None:
    element.pos, element.quat = _pos_quat(M)


def _set_contact(geom, contact: tuple[int, int]) -> None:
    geom.contype, geom.conaffinity = contact


def _link_to_frame(scene: Scene, link_frame: int, frame: int) -> pin.SE3:
    """Placement of ``frame`` in the frame of the link ``link_frame`` (same parent joint)."""
    return scene.model.frames[link_frame].placement.inverse() * scene.model.frames[frame].placement


OPENCV_TO_MUJOCO_CAMERA = pin.SE3(np.diag([1.0, -1.0, -1.0]), np.zeros(3))  # MuJoCo looks along -z, y up


def _add_shape(body, shape: m.Shape, loaded, where: tuple, spec: mujoco.MjSpec, name: str):
    g = body.add_geom(name=name)
    if isinstance(shape, m.Box):
        g.type, g.size = mujoco.mjtGeom.mjGEOM_BOX, np.asarray(shape.size) / 2
    elif isinstance(shape, m.Cylinder):
        g.type, g.size = mujoco.mjtGeom.mjGEOM_CYLINDER, [shape.radius, shape.length / 2, 0]
    elif isinstance(shape, m.Sphere):
        g.type, g.size = mujoco.mjtGeom.mjGEOM_SPHERE, [shape.radius, 0, 0]
    else:
        path = mujoco_mesh(resolve_uri(shape.file, loaded.directory, loaded.where(*where)), loaded.where(*where))
        mesh = spec.add_mesh(name=f"{name}_mesh", file=str(path))
        mesh.scale = shape.scale
        g.type, g.meshname = mujoco.mjtGeom.mjGEOM_MESH, mesh.name
    return g


# ------------------------------------------------------------------ builder
def _new_spec(scene: Scene, offscreen: tuple[int, int]) -> mujoco.MjSpec:
    spec = mujoco.MjSpec()
    spec.modelname = scene.problem.name or "manip"
    spec.compiler.degree = False
    spec.compiler.fusestatic = False
    spec.option.timestep = scene.problem.execution.timestep
    spec.option.integrator = mujoco.mjtIntegrator.mjINT_IMPLICITFAST
    spec.option.cone = mujoco.mjtCone.mjCONE_ELLIPTIC
    spec.option.impratio = 10.0
    widths = [offscreen[0]] + [c.resolution[0] for c in scene.cameras.values()]
    heights = [offscreen[1]] + [c.resolution[1] for c in scene.cameras.values()]
    spec.visual.global_.offwidth, spec.visual.global_.offheight = max(widths), max(heights)
    spec.visual.quality.offsamples = 0  # halves llvmpipe render time; marker accuracy is unchanged
    light = spec.worldbody.add_light(name="sun", pos=[0.5, -0.5, 2.0], dir=[-0.2, 0.2, -1.0])
    light.type = mujoco.mjtLightType.mjLIGHT_DIRECTIONAL
    light.castshadow = False  # shadows cost 4-5x render time on software GL
    return spec


def _urdf_body(loaded, uri: str, where: tuple, name: str, frame, prefix: str):
    child = urdf_spec(resolve_uri(uri, loaded.directory, loaded.where(*where)), loaded.where(*where),
                      allowed_root(uri, loaded.directory))
    root = child.worldbody.first_body()
    if root is None:
        raise ProblemError(f"{loaded.where(*where)}: the URDF '{uri}' of '{name}' has no link.")
    return frame.attach_body(root, prefix, "")


def _add_root_joints(root_body, scene: Scene, name: str) -> None:
    """The floating root of robot ``name`` on its root body: a planar one as slide x,
    slide y, hinge z (bounded as the planner bounds it), a free-flyer as a free joint."""
    root = scene.roots.get(name)
    if root is None:
        return
    joints = root_joint_names(f"{name}/root_joint", root.kind)
    if root.kind == "freeflyer":
        root_body.add_freejoint(name=joints[0])
        return
    lo, hi = scene.model.lowerPositionLimit, scene.model.upperPositionLimit
    axes = (("slide", [1, 0, 0]), ("slide", [0, 1, 0]), ("hinge", [0, 0, 1]))
    for k, (jname, (kind, axis)) in enumerate(zip(joints, axes)):
        j = root_body.add_joint(name=jname, axis=axis,
                                type=mujoco.mjtJoint.mjJNT_SLIDE if kind == "slide" else mujoco.mjtJoint.mjJNT_HINGE)
        if kind == "slide":
            j.range = [lo[root.idx_q + k], hi[root.idx_q + k]]
            j.limited = mujoco.mjtLimited.mjLIMITED_TRUE


def _add_robot(spec: mujoco.MjSpec, scene: Scene, name: str, robot: m.Robot) -> None:
    frame = spec.worldbody.add_frame()
    _place(frame, se3(robot.base))
    root = _urdf_body(scene.loaded, robot.urdf, ("robots", name, "urdf"), name, frame, f"{name}/")
    _add_root_joints(root, scene, name)
    # gravity compensation is a force from nowhere on every link: fine for an arm bolted to
    # the world or a base that rolls on its servos, not for a robot that stands: its motors
    # and its feet on the floor carry its weight
    standing = robot.root_joint == "freeflyer"
    for body in [root, *root.find_all(mujoco.mjtObj.mjOBJ_BODY)]:
        body.gravcomp = 0.0 if standing else 1.0
    for geom in root.find_all(mujoco.mjtObj.mjOBJ_GEOM):
        _set_contact(geom, ROBOT_CONTACT)
    model = scene.model
    for joint in root.find_all(mujoco.mjtObj.mjOBJ_JOINT):
        joint.armature = ARMATURE
        if model.existJointName(joint.name):
            jid = model.getJointId(joint.name)
            j = model.joints[jid]
            if j.nq == 1:
                joint.range = [model.lowerPositionLimit[j.idx_q], model.upperPositionLimit[j.idx_q]]
                joint.limited = mujoco.mjtLimited.mjLIMITED_TRUE
            effort = model.effortLimit[j.idx_v]
            if np.isfinite(effort) and effort > 0:
                joint.actfrcrange = [-effort, effort]
                joint.actfrclimited = mujoco.mjtLimited.mjLIMITED_TRUE


def _add_servo(spec: mujoco.MjSpec, joint: str, vmax: float) -> tuple[str, str, str]:
    pos = spec.add_actuator(name=f"{joint}/position", target=joint, trntype=mujoco.mjtTrn.mjTRN_JOINT)
    pos.set_to_position(kp=1.0, kv=0.0)  # gains are set from the mass matrix once compiled
    vel = spec.add_actuator(name=f"{joint}/velocity", target=joint, trntype=mujoco.mjtTrn.mjTRN_JOINT)
    vel.set_to_velocity(kv=1.0)
    if np.isfinite(vmax) and vmax > 0:
        vel.ctrlrange, vel.ctrllimited = [-vmax, vmax], mujoco.mjtLimited.mjLIMITED_TRUE
    return joint, pos.name, vel.name


def _add_servos(spec: mujoco.MjSpec, scene: Scene) -> list[tuple[str, str, str]]:
    """A position and a velocity servo per robot joint of the layout, and per axis of a
    planar root (the holonomic base: x, y, yaw velocity servos; the velocity range of x
    and y is the linear limit, the base may go faster diagonally than along either axis,
    which the controller's bound on the twist prevents). A free-flyer root gets none: it
    moves only by what the robot pushes on."""
    names = []
    model = scene.model
    for e in scene.layout:
        if e.kind == "joint":
            jid = model.getJointId(e.name)
            names.append(_add_servo(spec, e.name, model.velocityLimit[model.joints[jid].idx_v]))
        elif e.kind == "root" and e.nq == 4:
            for k, joint in enumerate(root_joint_names(e.name, "planar")):
                names.append(_add_servo(spec, joint, model.velocityLimit[e.idx_v + k]))
    return names


def _add_fingers(spec: mujoco.MjSpec, scene: Scene) -> dict[str, tuple[tuple[str, ...], tuple[float, ...], tuple[float, ...]]]:
    out = {}
    for gname, g in scene.grippers.items():
        if not isinstance(g.hold, FingerHold):
            continue
        actuators, closed = [], []
        for joint, lo, hi in zip(g.hold.joints, g.hold.open, g.hold.closed):
            j = spec.joint(joint)
            if j is None:
                raise ProblemError(f"gripper '{gname}': the MuJoCo model has no finger joint '{joint}'.")
            j.armature = FINGER_ARMATURE
            direction = np.sign(hi - lo) or 1.0
            a = spec.add_actuator(name=f"{gname}/{joint.split('/', 1)[1]}", target=joint, trntype=mujoco.mjtTrn.mjTRN_JOINT)
            a.set_to_position(kp=GRIP_FORCE / GRIP_SQUEEZE, dampratio=1.0)
            a.forcerange, a.forcelimited = [-2 * GRIP_FORCE, 2 * GRIP_FORCE], mujoco.mjtLimited.mjLIMITED_TRUE
            actuators.append(a.name)
            closed.append(hi + direction * GRIP_SQUEEZE)
        out[gname] = (tuple(actuators), tuple(g.hold.open), tuple(closed))
    return out


def _drop_locked_mimics(spec: mujoco.MjSpec, locked) -> None:
    """Remove the URDF's mimic couplings (joint equalities) that drive a locked joint: the
    planner holds each locked joint at its own value (PR2's finger tips at 0 with the
    fingers open), and a mimic fighting the lock would leave both somewhere between."""
    for eq in list(spec.equalities):
        if eq.type == mujoco.mjtEq.mjEQ_JOINT and eq.name2 and (eq.name1 in locked or eq.name2 in locked):
            spec.delete(eq)


def _stiffen_soles(spec: mujoco.MjSpec, scene: Scene) -> None:
    """The geoms of a standing robot's foot links take stiff contacts (as grasped objects
    do): MuJoCo's soft default lets a loaded sole creep millimetres on the floor."""
    model = scene.model
    for b in scene.balance.values():
        for fid in b.foot_frames:
            joint = model.frames[fid].parentJoint
            links = {f.name for f in model.frames if f.type == pin.FrameType.BODY and f.parentJoint == joint}
            for name in links:
                body = spec.body(name)
                for g in ([] if body is None else body.find_all(mujoco.mjtObj.mjOBJ_GEOM)):
                    g.condim, g.priority, g.friction = 4, 1, SOLE_FRICTION
                    g.solref, g.solimp = SOLE_SOLREF, OBJECT_SOLIMP


def _add_locks(spec: mujoco.MjSpec, scene: Scene) -> None:
    fingers = {j for g in scene.grippers.values() if isinstance(g.hold, FingerHold) for j in g.hold.joints}
    _drop_locked_mimics(spec, {j for j in scene.locked if j not in fingers})
    for joint, value in scene.locked.items():
        if joint in fingers:
            continue
        eq = spec.add_equality(name=f"{joint}/lock", type=mujoco.mjtEq.mjEQ_JOINT, name1=joint)
        eq.data[:5] = [value, 0, 0, 0, 0]


def _add_object(spec: mujoco.MjSpec, scene: Scene, name: str, obj: m.Object) -> None:
    if obj.urdf is not None:
        body = _urdf_body(scene.loaded, obj.urdf, ("objects", name, "urdf"), name, spec.worldbody.add_frame(), f"{name}/")
        geoms = body.find_all(mujoco.mjtObj.mjOBJ_GEOM)
        if "mass" in obj.model_fields_set:
            _set_mass(body, obj.mass)
    else:
        body = spec.worldbody.add_body(name=f"{name}/base_link")
        g = _add_shape(body, obj.shape, scene.loaded, ("objects", name, "shape"), spec, f"{name}/shape")
        g.mass = obj.mass
        geoms = [g]
    body.add_freejoint(name=free_joint_name(name))
    for g in geoms:
        _set_contact(g, OBJECT_CONTACT)
        g.condim, g.friction, g.priority = OBJECT_CONDIM, OBJECT_FRICTION, 1
        g.solref, g.solimp = OBJECT_SOLREF, OBJECT_SOLIMP
        g.rgba = obj.color


def _set_mass(body, mass: float) -> None:
    """The problem's ``mass`` for an object from a URDF: its inertia scaled with it (the
    same shape of mass, another density), as the planner's CoM ignores objects anyway."""
    if body.mass > 0:
        body.inertia = np.asarray(body.inertia) * (mass / body.mass)
    body.mass = mass


def _add_environment(spec: mujoco.MjSpec, scene: Scene, name: str, env: m.EnvironmentBody) -> None:
    frame = spec.worldbody.add_frame()
    _place(frame, se3(env.pose))
    if env.urdf is not None:
        body = _urdf_body(scene.loaded, env.urdf, ("environment", name, "urdf"), name, frame, f"{name}/")
        geoms = body.find_all(mujoco.mjtObj.mjOBJ_GEOM)
    else:
        body = frame.add_body(name=f"{name}/base_link")
        geoms = [_add_shape(body, env.shape, scene.loaded, ("environment", name, "shape"), spec, f"{name}/shape")]
    for g in geoms:
        _set_contact(g, ENVIRONMENT_CONTACT)
        g.rgba = env.color


def support_prism(surface: ContactSurface, placement: pin.SE3, thickness: float = SUPPORT_THICKNESS) -> np.ndarray:
    """Vertices (2N, 3), in the world, of the solid under a contact polygon: the polygon
    :math:`p_i` and its copy :math:`p_i - t\\,n` pushed ``thickness`` :math:`t` against its
    outward normal :math:`n`, both through the surface frame's ``placement``. A convex
    polygon makes a convex prism, which is what MuJoCo collides a mesh as."""
    top = surface.vertices @ placement.rotation.T + placement.translation
    normal = placement.rotation @ surface.normal
    return np.vstack([top, top - thickness * normal])


def _add_supports(spec: mujoco.MjSpec, scene: Scene) -> list[tuple[str, str]]:
    """One support per environment contact surface, in the world body (static)."""
    out = []
    for sname, surface in scene.surfaces.items():
        if surface.on_object:
            continue
        # an environment frame hangs on the universe joint: its placement is in the world
        prism = support_prism(surface, scene.model.frames[surface.frame_id].placement)
        mesh = spec.add_mesh(name=f"{sname}/support_mesh", uservert=prism.ravel().tolist())
        g = spec.worldbody.add_geom(name=f"{sname}/support", type=mujoco.mjtGeom.mjGEOM_MESH, meshname=mesh.name)
        _set_contact(g, SUPPORT_CONTACT)
        g.group, g.rgba = SUPPORT_GROUP, [0.5, 0.5, 0.5, 0.3]
        out.append((sname, g.name))
    return out


def foot_gap(scene: Scene, surface: ContactSurface) -> float:
    r"""How far ``surface``'s polygon lies beyond its object's collision geometry along
    its outward normal :math:`n`: :math:`n \cdot p - \max_{x \in G} n \cdot x`, the
    geometry :math:`G` bounded by the local boxes of its parts (exact for a box or a
    sphere seen along an axis), all in the object's joint frame."""
    body = scene.model.frames[surface.frame_id].placement
    normal = body.rotation @ surface.normal
    plane = float(normal @ (body.rotation @ surface.vertices[0] + body.translation))
    extent = -np.inf
    for go in scene.geom.geometryObjects:
        if go.parentJoint != surface.joint_id:
            continue
        go.geometry.computeLocalAABB()
        lo, hi = np.asarray(go.geometry.aabb_local.min_), np.asarray(go.geometry.aabb_local.max_)
        corners = np.array([[x, y, z] for x in (lo[0], hi[0]) for y in (lo[1], hi[1]) for z in (lo[2], hi[2])])
        world = corners @ go.placement.rotation.T + go.placement.translation
        extent = max(extent, float(np.max(world @ normal)))
    return plane - extent if np.isfinite(extent) else 0.0


def _add_feet(spec: mujoco.MjSpec, scene: Scene) -> None:
    """A solid between each object contact polygon and its object's geometry, where they
    are apart: the polygon extruded into the object by the gap (and ``FOOT_OVERLAP``)."""
    for sname, surface in scene.surfaces.items():
        if not surface.on_object:
            continue
        gap = foot_gap(scene, surface)
        if gap < FOOT_MIN_GAP:
            continue
        # the object's body frame in MuJoCo is its root link, the pinocchio joint frame
        prism = support_prism(surface, scene.model.frames[surface.frame_id].placement, gap + FOOT_OVERLAP)
        mesh = spec.add_mesh(name=f"{sname}/foot_mesh", uservert=prism.ravel().tolist())
        g = _body_of(spec, surface.owner).add_geom(name=f"{sname}/foot", type=mujoco.mjtGeom.mjGEOM_MESH, meshname=mesh.name)
        _set_contact(g, FOOT_CONTACT)
        g.condim, g.friction, g.priority = OBJECT_CONDIM, OBJECT_FRICTION, 1
        g.solref, g.solimp = OBJECT_SOLREF, OBJECT_SOLIMP
        g.group, g.rgba, g.density = SUPPORT_GROUP, [0.5, 0.5, 0.5, 0.3], 0.0  # massless: the object keeps its own mass


def _body_of(spec: mujoco.MjSpec, owner: str):
    """The body of an object or environment body (its root link)."""
    for name in (f"{owner}/base_link", f"{owner}/root_joint"):
        b = spec.body(name)
        if b is not None:
            return b
    return next(b for b in spec.bodies if b.name.startswith(f"{owner}/"))


def _add_markers(spec: mujoco.MjSpec, scene: Scene) -> None:
    bodies = list(scene.problem.objects.items()) + list(scene.problem.environment.items())
    for owner, b in bodies:
        for mname, mk in b.markers.items():
            name = f"{owner}/{mname}"
            plate_image = marker_plate(mk.dictionary, mk.id)
            rgb = np.repeat(plate_image.image[:, :, None], 3, axis=2)
            tex = spec.add_texture(name=f"{name}/texture", type=mujoco.mjtTexture.mjTEXTURE_2D,
                                   width=rgb.shape[1], height=rgb.shape[0], nchannel=3)
            tex.data = rgb.tobytes()
            mat = spec.add_material(name=f"{name}/material")
            mat.textures[mujoco.mjtTextureRole.mjTEXROLE_RGB] = tex.name
            half = plate_image.side(mk.size) / 2
            plate = _body_of(spec, owner).add_geom(name=name, type=mujoco.mjtGeom.mjGEOM_BOX, size=[half, half, PLATE_THICKNESS / 2])
            _place(plate, se3(mk.pose))
            plate.material, plate.contype, plate.conaffinity, plate.density = mat.name, 0, 0, 0.0
            plate.group = MARKER_GROUP


def _add_sites(spec: mujoco.MjSpec, scene: Scene) -> None:
    model = scene.model
    for gname, g in scene.grippers.items():
        site = spec.body(g.link).add_site(name=gname)
        _place(site, _link_to_frame(scene, model.getFrameId(g.link), g.frame_id))
    for hname, h in scene.handles.items():
        site = _body_of(spec, h.object).add_site(name=hname)
        _place(site, h.placement)


def _add_cameras(spec: mujoco.MjSpec, scene: Scene) -> None:
    model = scene.model
    for cname, c in scene.cameras.items():
        if c.parent is None:
            parent, placement = spec.worldbody, model.frames[c.frame_id].placement
        else:
            parent, placement = spec.body(c.parent), _link_to_frame(scene, model.getFrameId(c.parent), c.frame_id)
        cam = parent.add_camera(name=cname)
        _place(cam, placement * OPENCV_TO_MUJOCO_CAMERA)
        cam.fovy = float(np.rad2deg(c.fovy))  # MuJoCo's fovy is in degrees whatever the compiler says
        cam.resolution = list(c.resolution)


def _add_welds(spec: mujoco.MjSpec, scene: Scene) -> list[tuple[str, str, str, tuple[str, ...]]]:
    """One inactive weld per weld gripper and handle: (gripper, handle, weld name, names
    of the contact exclusions it switches on)."""
    out = []
    for gname, g in scene.grippers.items():
        if g.hold != "weld":
            continue
        for hname, h in scene.handles.items():
            if g.on_object and h.object == g.robot:
                continue  # an object's gripper never holds the object itself
            name = f"{gname}>{hname}"
            eq = spec.add_equality(name=name, type=mujoco.mjtEq.mjEQ_WELD, objtype=mujoco.mjtObj.mjOBJ_BODY,
                                   name1=g.link, name2=_body_of(spec, h.object).name)
            eq.active, eq.solref = False, WELD_SOLREF
            eq.data[10] = 1.0  # torque scale
            body = _body_of(spec, h.object).name
            out.append((gname, hname, name, tuple(_add_grasp_exclusion(spec, link, body) for link in _rigid_links(spec, scene, g))))
    return out


def _rigid_links(spec: mujoco.MjSpec, scene: Scene, g) -> list[str]:
    """The bodies of the links rigid with a gripper's link (those moved by the joint that
    moves it): planning's gripper body (``validation.clearance.is_grasp_contact``)."""
    model = scene.model
    joint = model.frames[g.frame_id].parentJoint
    names = [f.name for f in model.frames if f.type == pin.FrameType.BODY and f.parentJoint == joint]
    return [n for n in names if spec.body(n) is not None] or [g.link]


def _add_grasp_exclusion(spec: mujoco.MjSpec, link: str, body: str) -> str:
    """A contact exclusion between a link rigid with a weld gripper and an object's body,
    switched on by the simulator only while a weld of that gripper holds the object: the
    weld stands for the hand's hold, the object is then rigid with the hand, so their
    contacts would be forces inside one body (planning ignores them too). Left on,
    romeo_placard's placard pressed on the left wrist for 72 % of the final transfer (up
    to 6 N), and the wrist's pitch servo (0.6 N m) stayed at its torque limit."""
    name = f"held:{link}>{body}"
    if name not in {e.name for e in spec.excludes}:
        e = spec.add_exclude()
        e.name, e.bodyname1, e.bodyname2 = name, link, body
    return name


def _weld_exclusions(model: mujoco.MjModel, weld_names) -> dict[int, tuple[tuple[int, int], ...]]:
    """Each weld's contact exclusions with their signatures, every exclusion then turned
    off (signature 0: the world with itself, which never collides) until a weld holds."""
    out = {}
    for _, _, name, excluded in weld_names:
        ids = [mujoco.mj_name2id(model, mujoco.mjtObj.mjOBJ_EXCLUDE, n) for n in excluded]
        out[mujoco.mj_name2id(model, mujoco.mjtObj.mjOBJ_EQUALITY, name)] = tuple((k, int(model.exclude_signature[k])) for k in ids)
    model.exclude_signature[[k for pairs in out.values() for k, _ in pairs]] = 0
    return out


def _add_fixtures(spec: mujoco.MjSpec, scene: Scene) -> dict[str, str]:
    """One active weld to the world per object that is not movable: the fixture holding a
    part where it is (the simulator sets where: the init, or a perturbed pose)."""
    out = {}
    for name, obj in scene.problem.objects.items():
        if obj.movable:
            continue
        eq = spec.add_equality(name=f"{name}/fixture", type=mujoco.mjtEq.mjEQ_WELD, objtype=mujoco.mjtObj.mjOBJ_BODY,
                               name1="world", name2=_body_of(spec, name).name)
        eq.active, eq.solref = True, WELD_SOLREF
        eq.data[10] = 1.0
        out[name] = f"{name}/fixture"
    return out


def _standing_loads(scene: Scene) -> dict[str, float]:
    r"""The inertia (kg m^2 or kg) a standing robot's leg joint moves: the rest of the robot
    about its axis, since with the foot on the floor the joint turns the body, not the foot.

    With :math:`Y_{\mathrm{all}}` the composite spatial inertia of the robot, :math:`Y_j`
    that of the subtree of joint j (the foot side, world frame) and :math:`a_j` its world
    motion axis: :math:`I_j = a_j^T (Y_{\mathrm{all}} - Y_j)\,a_j` (an ankle of Talos:
    67 kg m^2, where the mass matrix's diagonal gives the foot's 0.03)."""
    model, data, q = scene.model, scene.model.createData(), scene.q_init
    pin.crba(model, data, q)
    pin.computeJointJacobians(model, data, q)
    out = {}
    for b in scene.balance.values():
        everything = data.oMi[b.root_joint].act(data.Ycrb[b.root_joint]).matrix()
        legs = {j for f in b.foot_frames for j in model.supports[model.frames[f].parentJoint]}
        for j in sorted(legs - {0, b.root_joint}):
            if model.joints[j].nv != 1:
                continue
            a = pin.getJointJacobian(model, data, j, pin.WORLD)[:, model.joints[j].idx_v]
            out[model.names[j]] = float(a @ (everything - data.oMi[j].act(data.Ycrb[j]).matrix()) @ a)
    return out


def _tune_servos(model: mujoco.MjModel, qpos: np.ndarray, servos: tuple[JointServo, ...],
                 loads: dict[str, float]) -> tuple[JointServo, ...]:
    r"""Gains of a critically damped servo of bandwidth ``SERVO_BANDWIDTH`` on each joint's
    inertia at the initial configuration: kp = I w^2, kv = 2 I w (a standing robot's legs:
    the load they carry, at ``STANDING_BANDWIDTH``); the servos with what they are tuned on.

    A leg joint's armature is raised to at least :math:`h k_v` (h the timestep). The
    implicit integrator moves the joint with the inertia :math:`M + h k_v`, but MuJoCo's
    contact solver sizes the sole's forces against :math:`M` alone; on Talos' ankle
    :math:`h k_v` = 6.7 kg m^2 against the foot's 0.13, and the soles, held by friction
    forces a twentieth of what a friction coefficient of 1 allows, crept 1.5 mm during
    talos_box (with the armature, 0.3 mm). The armature is the reflected inertia of the
    geared motors; the body these joints carry (67 kg m^2 about an ankle) hardly feels it."""
    data = mujoco.MjData(model)
    data.qpos[:] = qpos
    mujoco.mj_forward(model, data)
    M = np.zeros((model.nv, model.nv))
    mujoco.mj_fullM(model, data, M)
    tuned = []
    for s in servos:
        dof = model.jnt_dofadr[model.actuator_trnid[s.position, 0]]
        inertia, w = M[dof, dof], SERVO_BANDWIDTH
        if s.joint in loads:
            inertia, w = max(inertia, loads[s.joint]), STANDING_BANDWIDTH
            model.dof_armature[dof] = max(model.dof_armature[dof], model.opt.timestep * 2.0 * inertia * w)
        set_servo_gains(model, s, inertia, w)
        tuned.append(replace(s, inertia=float(inertia), bandwidth=float(w)))
    return tuple(tuned)


def set_servo_gains(model: mujoco.MjModel, s: JointServo, inertia: float, w: float) -> None:
    """kp = I w^2, kv = 2 I w on the position and velocity actuators of ``s``."""
    kp, kv = inertia * w ** 2, 2.0 * inertia * w
    model.actuator_gainprm[s.position, 0], model.actuator_biasprm[s.position, 1:3] = kp, (-kp, 0.0)
    model.actuator_gainprm[s.velocity, 0], model.actuator_biasprm[s.velocity, 1:3] = kv, (0.0, -kv)


def _ids(model: mujoco.MjModel, kind: mujoco.mjtObj, names: dict[str, str]) -> dict[str, int]:
    return {key: mujoco.mj_name2id(model, kind, name) for key, name in names.items()}


def _initial_qpos(model: mujoco.MjModel, layout: ConfigurationMap, scene: Scene) -> np.ndarray:
    """The scene's init, with the joints our layout lacks (fingers open, locked joints) at their value."""
    qpos = layout.qpos(scene.q_init, model.qpos0)
    for joint, value in scene.locked.items():
        jid = mujoco.mj_name2id(model, mujoco.mjtObj.mjOBJ_JOINT, joint)
        qpos[model.jnt_qposadr[jid]] = value
    return qpos


class FloatingRootNotSimulated(ProblemError):
    """A robot with a free-flyer root that does not stand on its feet (no ``balance``): nothing would hold it up."""


def _refuse_floating_roots(scene: Scene) -> None:
    for name, root in scene.roots.items():
        if root.kind == "planar" or name in scene.balance:
            continue
        raise FloatingRootNotSimulated(
            f"{scene.loaded.where('robots', name, 'root_joint')}: robot '{name}' has a free-flyer root but no 'balance': "
            "in MuJoCo nothing would hold it up, so its plans can be made and checked ('manip plan', 'manip "
            "check-plan') but not executed. Give it 'balance: {feet: [...]}' if it stands on its feet.")


def build_mujoco_model(scene: Scene, offscreen: tuple[int, int] = DEFAULT_OFFSCREEN) -> MujocoScene:
    """The MuJoCo model of ``scene`` (``offscreen``: the largest image, besides the cameras', that will be rendered)."""
    _refuse_floating_roots(scene)
    spec = _new_spec(scene, offscreen)
    for name, robot in scene.problem.robots.items():
        _add_robot(spec, scene, name, robot)
    for name, obj in scene.problem.objects.items():
        _add_object(spec, scene, name, obj)
    for name, env in scene.problem.environment.items():
        _add_environment(spec, scene, name, env)
    support_names = _add_supports(spec, scene)
    _add_feet(spec, scene)
    _stiffen_soles(spec, scene)
    _add_locks(spec, scene)
    servo_names = _add_servos(spec, scene)
    finger_names = _add_fingers(spec, scene)
    _add_markers(spec, scene)
    _add_sites(spec, scene)
    _add_cameras(spec, scene)
    weld_names = _add_welds(spec, scene)
    fixture_names = _add_fixtures(spec, scene)
    try:
        model = spec.compile()
    except ValueError as e:
        raise ProblemError(f"problem '{scene.problem.name}': MuJoCo cannot compile the simulation model ({str(e).splitlines()[0]}).") from None

    def actuator(name: str) -> int:
        return mujoco.mj_name2id(model, mujoco.mjtObj.mjOBJ_ACTUATOR, name)

    servos = tuple(JointServo(j, actuator(p), actuator(v)) for j, p, v in servo_names)
    fingers = {g: FingerServo(g, tuple(actuator(a) for a in acts), lo, hi) for g, (acts, lo, hi) in finger_names.items()}
    bases = {f"{n}/root_joint": se3(r.base) for n, r in scene.problem.robots.items() if n in scene.roots}
    layout = configuration_map(scene.layout, model, scene.nq, scene.nv, bases)
    qpos = _initial_qpos(model, layout, scene)
    servos = _tune_servos(model, qpos, servos, _standing_loads(scene))
    return MujocoScene(
        model=model,
        layout=layout,
        qpos_init=qpos,
        servos=servos,
        fingers=fingers,
        gripper_sites=_ids(model, mujoco.mjtObj.mjOBJ_SITE, {g: g for g in scene.grippers}),
        gripper_bodies=_ids(model, mujoco.mjtObj.mjOBJ_BODY, {g: f.link for g, f in scene.grippers.items()}),
        handle_sites=_ids(model, mujoco.mjtObj.mjOBJ_SITE, {h: h for h in scene.handles}),
        object_bodies={o: int(model.jnt_bodyid[mujoco.mj_name2id(model, mujoco.mjtObj.mjOBJ_JOINT, free_joint_name(o))]) for o in scene.objects},
        camera_ids=_ids(model, mujoco.mjtObj.mjOBJ_CAMERA, {c: c for c in scene.cameras}),
        marker_geoms=_ids(model, mujoco.mjtObj.mjOBJ_GEOM, {k: k for k in scene.markers}),
        welds={(g, h): mujoco.mj_name2id(model, mujoco.mjtObj.mjOBJ_EQUALITY, n) for g, h, n, _ in weld_names},
        weld_exclusions=_weld_exclusions(model, weld_names),
        supports=_ids(model, mujoco.mjtObj.mjOBJ_GEOM, dict(support_names)),
        fixtures=_ids(model, mujoco.mjtObj.mjOBJ_EQUALITY, fixture_names),
    )

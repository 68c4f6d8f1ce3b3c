r"""Standing robots: which links are feet, where they stand at init, and the support
polygon their soles span, checked against the problem (``robots.<r>.balance``).

At init each foot must rest on an environment contact surface: its frame origin on the
surface's plane (within :data:`REST_TOLERANCE`), inside its polygon, the foot's z axis
along the surface's normal. The support polygon is the convex hull of the soles'
corners (each sole a rectangle centred on its foot frame), in the frame of the first
foot; the robot's centre of mass (of its own bodies: what it holds is left out, as
HPP's static stability does) must project inside it at init.
"""

from __future__ import annotations

import difflib
from dataclasses import dataclass

import numpy as np
import pinocchio as pin

from manipulation.constraints.com import subtree_com
from manipulation.errors import ProblemError

REST_TOLERANCE = 1e-2
"""How far (m, and rad of tilt) a foot may be from the surface it rests on at init (a
humanoid's reference posture tilts its soles by a few mrad)."""


@dataclass(frozen=True)
class BalanceInfo:
    """A standing robot: its feet frames, the surface each rests on, the support polygon
    (half-planes ``normals @ p <= offsets`` in the first foot's frame, x-y) and the root
    joint whose subtree centre of mass is balanced."""

    robot: str
    mode: str  # 'fixed_feet' | 'sliding_feet'
    com: str  # 'relative' | 'support_polygon'
    margin: float
    feet: tuple[str, ...]  # robot-prefixed frame names
    foot_frames: tuple[int, ...]
    supports: tuple[str, ...]  # per foot, the contact surface it rests on at init
    root_joint: int
    polygon: np.ndarray  # (k, 2) hull vertices, counter-clockwise, first foot's frame
    normals: np.ndarray  # (k, 2) outward unit normals of the hull's edges
    offsets: np.ndarray  # (k,)


def convex_hull_2d(points: np.ndarray) -> np.ndarray:
    """Vertices of the convex hull of 2-d ``points``, counter-clockwise (monotone chain)."""
    pts = sorted(map(tuple, np.round(points, 12)))
    if len(pts) < 3:
        return np.array(pts)

    def turn(o, a, b) -> float:  # z of (a - o) x (b - o): > 0 turning left
        return (a[0] - o[0]) * (b[1] - o[1]) - (a[1] - o[1]) * (b[0] - o[0])

    def half(seq):
        out: list = []
        for p in seq:
            while len(out) >= 2 and turn(out[-2], out[-1], p) <= 0:
                out.pop()
            out.append(p)
        return out

    lower, upper = half(pts), half(reversed(pts))
    return np.array(lower[:-1] + upper[:-1])


def half_planes(polygon: np.ndarray, margin: float = 0.0) -> tuple[np.ndarray, np.ndarray]:
    r"""``(N, b)`` with :math:`N p \le b` inside the counter-clockwise ``polygon`` shrunk
    by ``margin`` (outward unit normals of its edges)."""
    edges = np.roll(polygon, -1, axis=0) - polygon
    normals = np.stack([edges[:, 1], -edges[:, 0]], axis=1)
    normals /= np.linalg.norm(normals, axis=1)[:, None]
    offsets = np.einsum("ij,ij->i", normals, polygon) - margin
    return normals, offsets


def _sole(scene_model: pin.Model, geom: pin.GeometryModel, frame: int, sole) -> tuple[float, float]:
    """Length and width of a foot's sole: given, or the x-y extent, in the foot frame, of
    the collision geometry on the foot's link."""
    if sole is not None:
        return float(sole[0]), float(sole[1])
    f = scene_model.frames[frame]
    corners = []
    for go in geom.geometryObjects:
        if go.parentJoint != f.parentJoint:
            continue
        bb = go.geometry.aabb_local
        lo, hi = np.asarray(bb.min_), np.asarray(bb.max_)
        box = np.array([[x, y, z] for x in (lo[0], hi[0]) for y in (lo[1], hi[1]) for z in (lo[2], hi[2])])
        M = f.placement.inverse() * go.placement  # geometry in the foot frame
        corners.append(box @ M.rotation.T + M.translation)
    if not corners:
        return 0.0, 0.0
    c = np.vstack(corners)
    return float(np.ptp(c[:, 0])), float(np.ptp(c[:, 1]))


def balance_infos(scene, q: np.ndarray) -> dict[str, BalanceInfo]:
    """The balance of every robot that declares one, checked at the init ``q``."""
    out = {}
    model, data = scene.model, scene.model.createData()
    pin.framesForwardKinematics(model, data, q)
    for rname, robot in scene.problem.robots.items():
        if robot.balance is None:
            continue
        out[rname] = _balance_of(scene, rname, robot, data, q)
    return out


def _balance_of(scene, rname: str, robot, data: pin.Data, q: np.ndarray) -> BalanceInfo:
    loaded, model, b = scene.loaded, scene.model, robot.balance
    where = lambda *k: loaded.where("robots", rname, "balance", *k)  # noqa: E731
    if rname not in scene.roots or scene.roots[rname].kind != "freeflyer":
        raise ProblemError(f"{where()}: robot '{rname}' stands on its feet but its root is {robot.root_joint}: a "
                           "balanced robot needs 'root_joint: freeflyer' (its base moves as its legs bend).")
    frames, supports, corners = [], [], []
    for i, foot in enumerate(b.feet):
        name = f"{rname}/{foot}"
        if not model.existFrame(name):
            links = sorted(f.name.split("/", 1)[1] for f in model.frames if f.name.startswith(f"{rname}/") and f.type == pin.FrameType.BODY)
            close = difflib.get_close_matches(foot, links, n=1)
            hint = f" Did you mean '{close[0]}'?" if close else ""
            raise ProblemError(f"{where('feet', i)}: robot '{rname}' has no link '{foot}' to stand on.{hint} "
                               "Name a link of its URDF (a sole frame).")
        fid = model.getFrameId(name)
        frames.append(fid)
        supports.append(_resting_surface(scene, data, fid, where("feet", i), foot))
    first = data.oMf[frames[0]]
    for fid in frames:
        length, width = _sole(model, scene.geom, fid, b.sole)
        if length <= 0 or width <= 0:
            raise ProblemError(f"{where('feet')}: foot '{model.frames[fid].name}' has no collision geometry to take its "
                               "sole from. Give balance.sole: [length, width].")
        rect = np.array([[sx * length / 2, sy * width / 2, 0.0] for sx in (-1, 1) for sy in (-1, 1)])
        M = first.inverse() * data.oMf[fid]
        corners.append(rect @ M.rotation.T + M.translation)
    polygon = convex_hull_2d(np.vstack(corners)[:, :2])
    normals, offsets = half_planes(polygon, b.margin)
    root = scene.roots[rname].joint_id
    com = first.inverse().act(subtree_com(model, model.createData(), q, root))[:2]
    limit = offsets if b.com == "support_polygon" else offsets + b.margin
    if np.any(normals @ com > limit + 1e-9):
        raise ProblemError(f"{where()}: at init the centre of mass of robot '{rname}' projects outside its feet's "
                           f"support polygon{' shrunk by the margin' if b.com == 'support_polygon' else ''} (at "
                           f"{np.round(com, 3).tolist()} in the frame of '{b.feet[0]}'): it would fall. Change its "
                           "init joints or root pose so that it stands over its feet.")
    return BalanceInfo(rname, b.mode, b.com, b.margin, tuple(f"{rname}/{f}" for f in b.feet), tuple(frames),
                       tuple(supports), root, polygon, normals, offsets)


def _resting_surface(scene, data: pin.Data, fid: int, where: str, foot: str) -> str:
    """The environment contact surface the foot frame rests on at init."""
    M = data.oMf[fid]
    best = None
    for s in scene.surfaces.values():
        if s.on_object:
            continue
        S = data.oMf[s.frame_id]
        n = S.rotation @ s.normal
        v = s.vertices @ S.rotation.T + S.translation
        height = float(n @ (M.translation - v[0]))
        tilt = float(np.arccos(np.clip(n @ M.rotation[:, 2], -1, 1)))
        inside = _inside(v, n, M.translation)
        if abs(height) <= REST_TOLERANCE and tilt <= REST_TOLERANCE and inside:
            return s.name
        gap = abs(height) + tilt + (0.0 if inside else 1.0)
        if best is None or gap < best[0]:
            best = (gap, s.name, height, tilt, inside)
    detail = (f" The nearest, '{best[1]}', is {best[2]:.3g} m away along its normal, tilted {best[3]:.3g} rad"
              f"{'' if best[4] else ', and the foot is outside its polygon'}." if best else " The environment has no contact surface.")
    raise ProblemError(f"{where}: foot '{foot}' does not rest on a contact surface of the environment at init.{detail} "
                       "Put the robot's root pose in init.roots so that its soles lie flat on a floor, and give the floor "
                       "a contact surface.")


def _inside(vertices: np.ndarray, normal: np.ndarray, p: np.ndarray) -> bool:
    edges = np.roll(vertices, -1, axis=0) - vertices
    return bool(np.all(np.cross(edges, p - vertices) @ normal >= -1e-9))


def ignore_feet_on_their_ground(scene) -> None:
    """Remove the collision pairs of each foot's link with the body it rests on: a sole
    on its floor touches it by construction (as a placed object its support), and the
    balance constraints keep it there."""
    geom = scene.geom
    keep = []
    for info in scene.balance.values():
        for fid, support in zip(info.foot_frames, info.supports):
            joint = scene.model.frames[fid].parentJoint
            owner = scene.surfaces[support].owner
            keep.append((joint, owner))
    drop = set()
    for k, p in enumerate(geom.collisionPairs):
        a, b = geom.geometryObjects[p.first], geom.geometryObjects[p.second]
        for joint, owner in keep:
            if (a.parentJoint == joint and scene.geometry_owner[p.second] == owner) or \
               (b.parentJoint == joint and scene.geometry_owner[p.first] == owner):
                drop.add(k)
    pairs = [(p.first, p.second) for k, p in enumerate(geom.collisionPairs) if k not in drop]
    geom.removeAllCollisionPairs()
    for first, second in pairs:
        geom.addCollisionPair(pin.CollisionPair(first, second))

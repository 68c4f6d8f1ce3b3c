"""Our configuration vector (``scene.layout``) and MuJoCo's ``qpos``/``qvel``, both ways.

Ours: robot joints first (a revolute or prismatic joint is one value; a continuous joint
is pinocchio's (cos t, sin t)), then one free-flyer per object as x y z qx qy qz qw, with
the velocity (v, w) both in the object frame. MuJoCo's free joint is x y z qw qx qy qz,
with the linear velocity in the world frame and the angular one in the body frame:

    v_ours = R^T v_mujoco,    w_ours = w_mujoco.

A robot's floating root (``roots.py``) is pinocchio's joint placed at the robot's ``base``
:math:`B`, its velocity the root link's body twist. A planar root is MuJoCo's slide x,
slide y and hinge z on the root body, in that order (so the slides move in the plane of
``base`` and the hinge turns about the moved origin, as pinocchio's ``x y cos sin``):

    qpos = (x, y, atan2(sin, cos)),    qvel = (R(yaw) (v_x, v_y), w_z).

A free-flyer root is a MuJoCo free joint, whose qpos is the world pose B M of the root link.

MuJoCo also holds joints our vector lacks (fingers, locked joints, mimic joints); they
keep the values of the ``qpos`` they are written into.
"""

from __future__ import annotations

from dataclasses import dataclass

import mujoco
import numpy as np
import pinocchio as pin

from manipulation.errors import ProblemError
from manipulation.scene.frames import LayoutEntry


@dataclass(frozen=True)
class FreeSlot:
    """An object's free-flyer: 7 + 6 of ours at ``idx_q``/``idx_v``, MuJoCo's at ``adr_q``/``adr_v``."""

    name: str
    idx_q: int
    idx_v: int
    adr_q: int
    adr_v: int


@dataclass(frozen=True)
class RootSlot:
    """A robot's floating root: ours at ``idx_q``/``idx_v``, MuJoCo's first joint of it at
    ``adr_q``/``adr_v``; ``base`` the placement the root joint moves from."""

    name: str
    kind: str  # 'planar' | 'freeflyer'
    idx_q: int
    idx_v: int
    adr_q: int
    adr_v: int
    base_rotation: np.ndarray  # (3, 3)
    base_translation: np.ndarray  # (3,)

    def write_qpos(self, q: np.ndarray, out: np.ndarray) -> None:
        i, a = self.idx_q, self.adr_q
        if self.kind == "planar":
            out[a:a + 3] = q[i], q[i + 1], np.arctan2(q[i + 3], q[i + 2])
            return
        R = pin.Quaternion(np.asarray(q[i + 3:i + 7], dtype=float)).normalized().matrix()
        out[a:a + 3] = self.base_rotation @ q[i:i + 3] + self.base_translation
        out[a + 3:a + 7] = _wxyz(self.base_rotation @ R)

    def read_q(self, qpos: np.ndarray, q: np.ndarray) -> None:
        i, a = self.idx_q, self.adr_q
        if self.kind == "planar":
            q[i:i + 4] = qpos[a], qpos[a + 1], np.cos(qpos[a + 2]), np.sin(qpos[a + 2])
            return
        R = self.base_rotation.T @ _rotation(qpos[a + 3:a + 7])
        q[i:i + 3] = self.base_rotation.T @ (qpos[a:a + 3] - self.base_translation)
        q[i + 3:i + 7] = pin.Quaternion(R).coeffs()

    def read_v(self, qvel: np.ndarray, qpos: np.ndarray, v: np.ndarray) -> None:
        i, a, d = self.idx_v, self.adr_q, self.adr_v
        if self.kind == "planar":
            c, s = np.cos(qpos[a + 2]), np.sin(qpos[a + 2])
            xd, yd = qvel[d], qvel[d + 1]
            v[i:i + 3] = c * xd + s * yd, -s * xd + c * yd, qvel[d + 2]
            return
        R = _rotation(qpos[a + 3:a + 7])
        v[i:i + 3] = R.T @ qvel[d:d + 3]
        v[i + 3:i + 6] = qvel[d + 3:d + 6]

    def write_qvel(self, v: np.ndarray, qpos: np.ndarray, out: np.ndarray) -> None:
        i, a, d = self.idx_v, self.adr_q, self.adr_v
        if self.kind == "planar":
            out[d:d + 3] = planar_base_velocity(v[i:i + 3], qpos[a + 2])
            return
        R = _rotation(qpos[a + 3:a + 7])
        out[d:d + 3] = R @ v[i:i + 3]
        out[d + 3:d + 6] = v[i + 3:i + 6]


def planar_base_velocity(twist: np.ndarray, yaw: float) -> np.ndarray:
    """MuJoCo's (xdot, ydot, yawdot) of a planar root for its body twist (v_x, v_y, w_z) at ``yaw``."""
    c, s = np.cos(yaw), np.sin(yaw)
    return np.array([c * twist[0] - s * twist[1], s * twist[0] + c * twist[1], twist[2]])


def _wxyz(R: np.ndarray) -> np.ndarray:
    x, y, z, w = pin.Quaternion(R).coeffs()
    return np.array([w, x, y, z])


@dataclass(frozen=True)
class ConfigurationMap:
    """Index arrays between our vectors (sizes ``nq``, ``nv``) and MuJoCo's."""

    nq: int
    nv: int
    scalar_q: np.ndarray  # our index of each 1-value joint
    scalar_v: np.ndarray
    scalar_adr_q: np.ndarray  # its qpos address
    scalar_adr_v: np.ndarray
    circle_q: np.ndarray  # our index of cos t of each continuous joint (sin t follows)
    circle_v: np.ndarray
    circle_adr_q: np.ndarray
    circle_adr_v: np.ndarray
    objects: tuple[FreeSlot, ...]
    roots: tuple[RootSlot, ...] = ()

    def qpos(self, q: np.ndarray, base: np.ndarray) -> np.ndarray:
        """MuJoCo's qpos for our ``q``; joints we do not have keep their value in ``base``."""
        out = np.array(base, dtype=float, copy=True)
        out[self.scalar_adr_q] = q[self.scalar_q]
        out[self.circle_adr_q] = np.arctan2(q[self.circle_q + 1], q[self.circle_q])
        for o in self.objects:
            out[o.adr_q:o.adr_q + 3] = q[o.idx_q:o.idx_q + 3]
            x, y, z, w = q[o.idx_q + 3:o.idx_q + 7]
            out[o.adr_q + 3:o.adr_q + 7] = np.array([w, x, y, z]) / np.linalg.norm((x, y, z, w))
        for r in self.roots:
            r.write_qpos(q, out)
        return out

    def configuration(self, qpos: np.ndarray) -> np.ndarray:
        """Our configuration vector read from MuJoCo's ``qpos``."""
        q = np.empty(self.nq)
        q[self.scalar_q] = qpos[self.scalar_adr_q]
        angles = qpos[self.circle_adr_q]
        q[self.circle_q], q[self.circle_q + 1] = np.cos(angles), np.sin(angles)
        for o in self.objects:
            q[o.idx_q:o.idx_q + 3] = qpos[o.adr_q:o.adr_q + 3]
            w, x, y, z = qpos[o.adr_q + 3:o.adr_q + 7]
            q[o.idx_q + 3:o.idx_q + 7] = (x, y, z, w)
        for r in self.roots:
            r.read_q(qpos, q)
        return q

    def velocity(self, qvel: np.ndarray, qpos: np.ndarray) -> np.ndarray:
        """Our velocity vector read from MuJoCo's ``qvel`` (``qpos`` gives the object frames)."""
        v = np.empty(self.nv)
        v[self.scalar_v] = qvel[self.scalar_adr_v]
        v[self.circle_v] = qvel[self.circle_adr_v]
        for o in self.objects:
            R = _rotation(qpos[o.adr_q + 3:o.adr_q + 7])
            v[o.idx_v:o.idx_v + 3] = R.T @ qvel[o.adr_v:o.adr_v + 3]
            v[o.idx_v + 3:o.idx_v + 6] = qvel[o.adr_v + 3:o.adr_v + 6]
        for r in self.roots:
            r.read_v(qvel, qpos, v)
        return v

    def qvel(self, v: np.ndarray, qpos: np.ndarray, base: np.ndarray) -> np.ndarray:
        """MuJoCo's qvel for our ``v`` at ``qpos``; other joints keep their value in ``base``."""
        out = np.array(base, dtype=float, copy=True)
        out[self.scalar_adr_v] = v[self.scalar_v]
        out[self.circle_adr_v] = v[self.circle_v]
        for o in self.objects:
            R = _rotation(qpos[o.adr_q + 3:o.adr_q + 7])
            out[o.adr_v:o.adr_v + 3] = R @ v[o.idx_v:o.idx_v + 3]
            out[o.adr_v + 3:o.adr_v + 6] = v[o.idx_v + 3:o.idx_v + 6]
        for r in self.roots:
            r.write_qvel(v, qpos, out)
        return out


def _rotation(quat_wxyz: np.ndarray) -> np.ndarray:
    R = np.empty(9)
    mujoco.mju_quat2Mat(R, np.asarray(quat_wxyz, dtype=float))
    return R.reshape(3, 3)


def free_joint_name(obj: str) -> str:
    """The MuJoCo name of an object's free joint."""
    return f"{obj}/root_joint"


PLANAR_AXES = ("x", "y", "yaw")


def root_joint_names(root: str, kind: str) -> tuple[str, ...]:
    """The MuJoCo joints of a robot's floating root ``<robot>/root_joint``: a planar one's
    three (slide x, slide y, hinge yaw), a free-flyer's free joint."""
    return tuple(f"{root}/{a}" for a in PLANAR_AXES) if kind == "planar" else (root,)


def configuration_map(layout: tuple[LayoutEntry, ...], model: mujoco.MjModel, nq: int, nv: int,
                      bases: dict[str, pin.SE3] | None = None) -> ConfigurationMap:
    """The map between our layout and the joints of ``model`` that carry the same names
    (``bases``: the placement of each floating root joint, by its name; identity if absent)."""
    scalar: list[tuple[int, int, int, int]] = []
    circle: list[tuple[int, int, int, int]] = []
    objects: list[FreeSlot] = []
    roots: list[RootSlot] = []
    for e in layout:
        if e.kind == "root":
            kind = "planar" if e.nq == 4 else "freeflyer"
            name = root_joint_names(e.name, kind)[0]
        else:
            name = free_joint_name(e.name) if e.kind == "object" else e.name
        jid = mujoco.mj_name2id(model, mujoco.mjtObj.mjOBJ_JOINT, name)
        if jid < 0:
            raise ProblemError(f"the MuJoCo model has no joint '{name}' for the configuration variable(s) {', '.join(e.variables())}.")
        adr_q, adr_v = int(model.jnt_qposadr[jid]), int(model.jnt_dofadr[jid])
        if e.kind == "root":
            B = (bases or {}).get(e.name, pin.SE3.Identity())
            roots.append(RootSlot(e.name, kind, e.idx_q, e.idx_v, adr_q, adr_v, B.rotation.copy(), B.translation.copy()))
        elif e.kind == "object":
            objects.append(FreeSlot(e.name, e.idx_q, e.idx_v, adr_q, adr_v))
        elif e.nq == 1 and e.nv == 1:
            scalar.append((e.idx_q, e.idx_v, adr_q, adr_v))
        elif e.nq == 2 and e.nv == 1:
            circle.append((e.idx_q, e.idx_v, adr_q, adr_v))
        else:
            raise ProblemError(f"joint '{e.name}' has {e.nq} configuration variables: the simulation supports 1-dof joints and continuous joints on robots.")

    def column(rows: list[tuple[int, int, int, int]], k: int) -> np.ndarray:
        return np.array([r[k] for r in rows], dtype=int)

    return ConfigurationMap(
        nq, nv,
        column(scalar, 0), column(scalar, 1), column(scalar, 2), column(scalar, 3),
        column(circle, 0), column(circle, 1), column(circle, 2), column(circle, 3),
        tuple(objects), tuple(roots),
    )

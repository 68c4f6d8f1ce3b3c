"""Our configuration vector (``scene.layout``) and MuJoCo's ``qpos``/``qvel``, both ways.

Ours: robot joints first (a revolute or prismatic joint is one value; a continuous joint
is pinocchio's (cos t, sin t)), then one free-flyer per object as x y z qx qy qz qw, with
the velocity (v, w) both in the object frame. MuJoCo's free joint is x y z qw qx qy qz,
with the linear velocity in the world frame and the angular one in the body frame:

    v_ours = R^T v_mujoco,    w_ours = w_mujoco.

MuJoCo also holds joints our vector lacks (fingers, locked joints, mimic joints); they
keep the values of the ``qpos`` they are written into.
"""

from __future__ import annotations

from dataclasses import dataclass

import mujoco
import numpy as np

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

    def qpos(self, q: np.ndarray, base: np.ndarray) -> np.ndarray:
        """MuJoCo's qpos for our ``q``; joints we do not have keep their value in ``base``."""
        out = np.array(base, dtype=float, copy=True)
        out[self.scalar_adr_q] = q[self.scalar_q]
        out[self.circle_adr_q] = np.arctan2(q[self.circle_q + 1], q[self.circle_q])
        for o in self.objects:
            out[o.adr_q:o.adr_q + 3] = q[o.idx_q:o.idx_q + 3]
            x, y, z, w = q[o.idx_q + 3:o.idx_q + 7]
            out[o.adr_q + 3:o.adr_q + 7] = np.array([w, x, y, z]) / np.linalg.norm((x, y, z, w))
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
        return out


def _rotation(quat_wxyz: np.ndarray) -> np.ndarray:
    R = np.empty(9)
    mujoco.mju_quat2Mat(R, np.asarray(quat_wxyz, dtype=float))
    return R.reshape(3, 3)


def free_joint_name(obj: str) -> str:
    """The MuJoCo name of an object's free joint."""
    return f"{obj}/root_joint"


def configuration_map(layout: tuple[LayoutEntry, ...], model: mujoco.MjModel, nq: int, nv: int) -> ConfigurationMap:
    """The map between our layout and the joints of ``model`` that carry the same names."""
    scalar: list[tuple[int, int, int, int]] = []
    circle: list[tuple[int, int, int, int]] = []
    objects: list[FreeSlot] = []
    for e in layout:
        name = free_joint_name(e.name) if e.kind == "object" else e.name
        jid = mujoco.mj_name2id(model, mujoco.mjtObj.mjOBJ_JOINT, name)
        if jid < 0:
            raise ProblemError(f"the MuJoCo model has no joint '{name}' for the configuration variable(s) {', '.join(e.variables())}.")
        adr_q, adr_v = int(model.jnt_qposadr[jid]), int(model.jnt_dofadr[jid])
        if e.kind == "object":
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
        tuple(objects),
    )

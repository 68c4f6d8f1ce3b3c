"""A mobile base during execution: how far it is from its planned pose, and whether it hits
something.

Per segment and per planar root, the largest position error
:math:`\\|(x, y) - (x^*, y^*)(t)\\|` (m, in the plane of the robot's ``base``) and yaw
error :math:`|\\psi - \\psi^*(t)|` (rad, wrapped) of the simulated root against the plan.
The base collides when a geom of its rigid body (the root link and the links welded to it,
which no joint of its own moves) touches a body that is not the robot's own, deeper than
:data:`BASE_CONTACT_DEPTH`: the planner kept the base clear of everything, so a contact is
a world that differs from the plan, and the run stops there.
"""

from __future__ import annotations

from dataclasses import dataclass, field

import mujoco
import numpy as np

BASE_CONTACT_DEPTH = 0.001  # m of penetration that counts as a collision (MuJoCo's soft contacts touch before)


@dataclass
class BaseTrack:
    """One planar root: its slot in our layout, the MuJoCo bodies of its rigid base, and
    the errors of the running segment."""

    robot: str
    idx_q: int
    bodies: frozenset[int]
    own_bodies: frozenset[int]  # every body of the robot
    position: float = 0.0
    yaw: float = 0.0

    def summary(self) -> dict[str, float]:
        return {"base_position_error": self.position, "base_yaw_error": self.yaw}


@dataclass(frozen=True)
class BaseCollision:
    robot: str
    body: str  # the base link that touched
    other: str  # the body it touched
    depth: float  # m


def _rigid_bodies(model: mujoco.MjModel, root: int) -> frozenset[int]:
    """``root`` and its descendants reached through bodies without joints."""
    out, stack = {root}, [root]
    while stack:
        b = stack.pop()
        for child in np.flatnonzero(model.body_parentid == b):
            if child != b and model.body_jntnum[child] == 0:
                out.add(int(child))
                stack.append(int(child))
    return frozenset(out)


def _robot_bodies(model: mujoco.MjModel, robot: str) -> frozenset[int]:
    prefix = f"{robot}/"
    return frozenset(b for b in range(model.nbody) if (mujoco.mj_id2name(model, mujoco.mjtObj.mjOBJ_BODY, b) or "").startswith(prefix))


@dataclass
class BaseMonitor:
    """The planar roots of a simulated scene, watched segment by segment."""

    model: mujoco.MjModel
    tracks: tuple[BaseTrack, ...]
    trajectory: object = field(default=None, repr=False)

    @classmethod
    def of(cls, scene, sim) -> BaseMonitor | None:
        """The monitor of the scene's planar roots (None if it has none)."""
        model = sim.model
        tracks = []
        for slot in sim.mj.layout.roots:
            if slot.kind != "planar":
                continue
            robot = slot.name.rsplit("/", 1)[0]
            root_body = int(model.jnt_bodyid[mujoco.mj_name2id(model, mujoco.mjtObj.mjOBJ_JOINT, f"{slot.name}/x")])
            tracks.append(BaseTrack(robot, slot.idx_q, _rigid_bodies(model, root_body), _robot_bodies(model, robot)))
        return cls(model, tuple(tracks)) if tracks else None

    def begin(self, trajectory) -> None:
        """A new segment along ``trajectory`` (a ``JointTrajectory`` of the composite q)."""
        self.trajectory = trajectory
        for tr in self.tracks:
            tr.position = tr.yaw = 0.0

    def update(self, q_sim: np.ndarray, t: float) -> None:
        """Take the errors of the simulated configuration ``q_sim`` at time ``t``."""
        q_star, _ = self.trajectory.sample(t)
        for tr in self.tracks:
            i = tr.idx_q
            tr.position = max(tr.position, float(np.linalg.norm(q_sim[i:i + 2] - q_star[i:i + 2])))
            yaw = np.arctan2(q_sim[i + 3], q_sim[i + 2]) - np.arctan2(q_star[i + 3], q_star[i + 2])
            tr.yaw = max(tr.yaw, float(abs((yaw + np.pi) % (2 * np.pi) - np.pi)))

    def collision(self, data: mujoco.MjData) -> BaseCollision | None:
        """The deepest contact of a base with what is not its robot, if deeper than :data:`BASE_CONTACT_DEPTH`."""
        worst = None
        # called every control step: the contacts are filtered as arrays (a Python object
        # per contact took most of a mobile base's monitoring time), in their order
        contacts = data.contact
        depth = -contacts.dist[:data.ncon]
        for k in np.flatnonzero(depth > BASE_CONTACT_DEPTH):
            d = float(depth[k])
            b1, b2 = int(self.model.geom_bodyid[contacts.geom1[k]]), int(self.model.geom_bodyid[contacts.geom2[k]])
            for tr in self.tracks:
                for mine, other in ((b1, b2), (b2, b1)):
                    if mine in tr.bodies and other not in tr.own_bodies and (worst is None or d > worst.depth):
                        worst = BaseCollision(tr.robot, self._name(mine), self._name(other), d)
        return worst

    def _name(self, body: int) -> str:
        return mujoco.mj_id2name(self.model, mujoco.mjtObj.mjOBJ_BODY, body) or f"body {body}"

    def summary(self) -> dict[str, dict[str, float]]:
        """Per robot, the segment's largest base errors."""
        return {tr.robot: tr.summary() for tr in self.tracks}

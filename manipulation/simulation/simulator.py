"""A running simulation of a scene: the joint state a controller reads, the joint
references it sends, grasps and releases, cameras, and the ground truth of objects.

Joint servos: each robot joint follows ``force = kp (q* - q) + kv (v* - v)`` with
gravity compensated, so a kinematic controller that integrates its velocity command
``q* <- q* + v* dt`` and sends both tracks within about 1 mrad at 0.4 rad/s (3-4 mrad
just after a step in velocity). Vectors are in our layout (``scene.layout``, size ``nq``/``nv``);
object entries are read, never commanded.
"""

from __future__ import annotations

import os

os.environ.setdefault("MUJOCO_GL", "egl")

import mujoco  # noqa: E402
import numpy as np  # noqa: E402
import pinocchio as pin  # noqa: E402

from manipulation.errors import ProblemError  # noqa: E402
from manipulation.simulation.layout import planar_base_velocity  # noqa: E402
from manipulation.simulation.mjcf import MARKER_GROUP, OPENCV_TO_MUJOCO_CAMERA, MujocoScene, set_servo_gains  # noqa: E402


HOLD_REACH = 0.03  # m: closed fingers this close to a handle hold what it belongs to
HIDDEN_GROUP = 5  # a geom group MuJoCo's default visual options do not draw
SATURATION_ERROR = 0.05  # rad (or m): a payload servo reaches its torque limit no closer to its reference (the executor keeps its reference this close)


def _pose(pos: np.ndarray, mat: np.ndarray) -> pin.SE3:
    return pin.SE3(np.asarray(mat, dtype=float).reshape(3, 3).copy(), np.asarray(pos, dtype=float).copy())


def _wxyz(R: np.ndarray) -> np.ndarray:
    x, y, z, w = pin.Quaternion(R).coeffs()
    return np.array([w, x, y, z])


class Simulator:
    """MuJoCo data of a :class:`MujocoScene`, stepped at the model's timestep.

    ``data`` and ``model`` stay public for what this class does not wrap."""

    def __init__(self, mj: MujocoScene, q: np.ndarray | None = None) -> None:
        self.mj = mj
        self.model = mj.model
        self.data = mujoco.MjData(mj.model)
        self._renderers: dict[tuple[int, int, bool], mujoco.Renderer] = {}
        qadr = {s: int(self.model.jnt_qposadr[self.model.actuator_trnid[s.position, 0]]) for s in mj.servos}
        # a planar root's three servos (x, y, yaw): driven from its (x, y, cos, sin) and body twist
        self._bases = tuple(r for r in mj.layout.roots if r.kind == "planar")
        base_adr = {r.adr_q + k: (r, k) for r in self._bases for k in range(3)}
        self._base_act = {(r.name, k): (s.position, s.velocity) for s in mj.servos if qadr[s] in base_adr
                          for r, k in [base_adr[qadr[s]]]}
        servos = [s for s in mj.servos if qadr[s] not in base_adr]
        self._servo_qadr = np.array([qadr[s] for s in servos], dtype=int)
        self._pos_act = np.array([s.position for s in servos], dtype=int)
        self._vel_act = np.array([s.velocity for s in servos], dtype=int)
        self._servo_q, self._servo_v, self._circle = self._servo_indices()
        self._has_circle = bool(self._circle.any())
        self._servo_joint = np.array([int(self.model.actuator_trnid[s.position, 0]) for s in mj.servos], dtype=int)
        self.reset(q)

    def _servo_indices(self) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """Per servo: our configuration index (cos t for a continuous joint), our velocity
        index, and whether the joint is continuous."""
        layout = self.mj.layout
        by_adr = {int(a): (int(i), int(j), False) for a, i, j in zip(layout.scalar_adr_q, layout.scalar_q, layout.scalar_v)}
        by_adr.update({int(a): (int(i), int(j), True) for a, i, j in zip(layout.circle_adr_q, layout.circle_q, layout.circle_v)})
        rows = [by_adr[int(a)] for a in self._servo_qadr]
        return (np.array([r[0] for r in rows], dtype=int), np.array([r[1] for r in rows], dtype=int),
                np.array([r[2] for r in rows], dtype=bool))

    # -------------------------------------------------------------- state
    @property
    def time(self) -> float:
        return float(self.data.time)

    @property
    def timestep(self) -> float:
        return float(self.model.opt.timestep)

    def reset(self, q: np.ndarray | None = None) -> None:
        """Back to time 0 at ``q`` (default: the scene's init), at rest, fingers open, welds off,
        servos holding the posture."""
        mujoco.mj_resetData(self.model, self.data)
        self.data.qpos[:] = self.mj.qpos_init if q is None else self.mj.layout.qpos(q, self.mj.qpos_init)
        self.data.eq_active[:] = self.model.eq_active0  # welds are built inactive
        for marker in self.mj.marker_geoms:  # an occlusion of an earlier run on the same model ends
            self.set_marker_visible(marker, True)
        mujoco.mj_forward(self.model, self.data)
        self._hold_fixtures()
        self.data.ctrl[self._pos_act] = self.data.qpos[self._servo_qadr]
        self.data.ctrl[self._vel_act] = 0.0
        for (name, k), (pos, vel) in self._base_act.items():
            r = next(b for b in self._bases if b.name == name)
            self.data.ctrl[pos], self.data.ctrl[vel] = self.data.qpos[r.adr_q + k], 0.0
        for f in self.mj.fingers.values():
            self.data.ctrl[list(f.actuators)] = f.open
        self._tune_for_payloads()
        self._exclude_held_contacts()

    def configuration(self) -> np.ndarray:
        """The simulated configuration in our layout (robots and objects)."""
        return self.mj.layout.configuration(self.data.qpos)

    def velocity(self) -> np.ndarray:
        """The simulated velocity in our layout (object velocities in the object frame)."""
        return self.mj.layout.velocity(self.data.qvel, self.data.qpos)

    # -------------------------------------------------------------- commands
    def command(self, q_ref: np.ndarray, v_ref: np.ndarray | None = None) -> None:
        """Joint references for every robot joint: positions ``q_ref`` (size nq) and
        feed-forward velocities ``v_ref`` (size nv, default zero), in our layout. A
        continuous joint is driven the short way round to its reference angle."""
        target = np.asarray(q_ref, dtype=float)[self._servo_q]
        if self._has_circle:
            c = self._servo_q[self._circle]
            target[self._circle] = np.arctan2(q_ref[c + 1], q_ref[c])
            current = self.data.qpos[self._servo_qadr]
            target = current + _wrap(target - current, self._circle)
        self.data.ctrl[self._pos_act] = target
        self.data.ctrl[self._vel_act] = 0.0 if v_ref is None else np.asarray(v_ref, dtype=float)[self._servo_v]
        for r in self._bases:
            self._command_base(r, np.asarray(q_ref, dtype=float), v_ref)

    def _command_base(self, r, q_ref: np.ndarray, v_ref: np.ndarray | None) -> None:
        """A planar root's servos: x, y and yaw (the short way round) of ``q_ref``; the body
        twist of ``v_ref`` turned into the base frame at the reference yaw."""
        i, a = r.idx_q, r.adr_q
        yaw = float(np.arctan2(q_ref[i + 3], q_ref[i + 2]))
        current = self.data.qpos[a + 2]
        targets = (q_ref[i], q_ref[i + 1], current + (yaw - current + np.pi) % (2 * np.pi) - np.pi)
        twist = np.zeros(3) if v_ref is None else np.asarray(v_ref, dtype=float)[r.idx_v:r.idx_v + 3]
        rates = planar_base_velocity(twist, yaw)
        for k in range(3):
            pos, vel = self._base_act[(r.name, k)]
            self.data.ctrl[pos], self.data.ctrl[vel] = targets[k], rates[k]

    def step(self, n: int = 1) -> None:
        """Advance ``n`` timesteps with the current commands."""
        mujoco.mj_step(self.model, self.data, nstep=n)

    # -------------------------------------------------------------- grasping
    def grasp(self, gripper: str, handle: str) -> None:
        """Hold what ``handle`` belongs to: a ``weld`` gripper welds it where it is now
        (no pull), a ``fingers`` gripper closes its fingers."""
        if gripper in self.mj.fingers:
            self.close_fingers(gripper)
        else:
            self.activate_weld(gripper, handle)
            self._tune_for_payloads()

    def release(self, gripper: str) -> None:
        """Let go: welds of ``gripper`` off, or its fingers open."""
        if gripper in self.mj.fingers:
            self.open_fingers(gripper)
        else:
            for (g, _), eq in self.mj.welds.items():
                if g == gripper:
                    self.data.eq_active[eq] = 0
            self._tune_for_payloads()
            self._exclude_held_contacts()

    def _exclude_held_contacts(self) -> None:
        """A weld gripper's link and the object it holds by a weld do not collide while the
        weld holds (``mjcf._add_grasp_exclusion``); they do again from the release."""
        on: dict[int, int] = {}
        for eq, pairs in self.mj.weld_exclusions.items():
            for k, signature in pairs:
                if self.data.eq_active[eq]:
                    on[k] = signature
                else:
                    on.setdefault(k, 0)
        for k, signature in on.items():
            self.model.exclude_signature[k] = signature

    def _tune_for_payloads(self) -> None:
        r"""The servos' gains on the inertia they move now: the joints that carry a gripper
        holding an object by its weld also turn that object, which the robot's mass
        matrix the servos were tuned on does not hold (a robot's controller switches to its
        payload's gains at the grasp). Joint j with axis :math:`a` through :math:`p`
        (world) moves an object of mass :math:`m`, CoM :math:`c` and central inertia
        :math:`I_c` with :math:`m \lVert a \times (c - p) \rVert^2 + a^T I_c a`; kp and kv
        keep each servo's bandwidth."""
        m, d = self.model, self.data
        mujoco.mj_kinematics(m, d)
        extra = np.zeros(len(self._servo_joint))
        for eq in self.mj.welds.values():
            if not d.eq_active[eq]:
                continue
            link, obj = int(m.eq_obj1id[eq]), int(m.eq_obj2id[eq])
            carried = self._joints_above(link)
            mass, com = float(m.body_mass[obj]), d.xipos[obj]
            R = d.ximat[obj].reshape(3, 3)
            central = R @ np.diag(m.body_inertia[obj]) @ R.T
            for k, j in enumerate(self._servo_joint):
                if j in carried and m.jnt_type[j] == mujoco.mjtJoint.mjJNT_HINGE:
                    a = d.xaxis[j]
                    extra[k] += mass * float(np.sum(np.cross(a, com - d.xanchor[j]) ** 2)) + float(a @ central @ a)
        for s, more in zip(self.mj.servos, extra):
            if s.bandwidth > 0:  # a servo the model was built with (not one tuned by hand)
                set_servo_gains(m, s, s.inertia + more, self._payload_bandwidth(s, s.inertia + more) if more > 0 else s.bandwidth)

    def _payload_bandwidth(self, s, inertia: float) -> float:
        """A servo's bandwidth on a payload, lowered where its torque limit would be reached
        closer than :data:`SATURATION_ERROR` to its reference: tuned on the payload, a
        weak joint's stiffness asks for its whole torque at a few mrad, and the servo then
        swings from one limit to the other (romeo_placard's left wrist pitch, 0.6 N m,
        at most 0.18 rad off the plan carrying the 0.1 kg placard, 0.38 rad without the cap)."""
        j = int(self.model.actuator_trnid[s.position, 0])
        if not self.model.jnt_actfrclimited[j]:
            return s.bandwidth
        limit = float(self.model.jnt_actfrcrange[j, 1])
        return min(s.bandwidth, float(np.sqrt(limit / (SATURATION_ERROR * inertia))))

    def _joints_above(self, body: int) -> set[int]:
        """The joints between ``body`` and the world."""
        m, out = self.model, set()
        while body > 0:
            out.update(range(m.body_jntadr[body], m.body_jntadr[body] + m.body_jntnum[body]))
            body = int(m.body_parentid[body])
        return out

    def activate_weld(self, gripper: str, handle: str) -> None:
        """Turn on the weld of ``gripper`` with the object of ``handle``, at their current
        relative pose (MuJoCo's relpose is body2 in body1: link^-1 * object)."""
        self._weld_as_is(self._weld(gripper, handle))
        self._exclude_held_contacts()

    def _weld_as_is(self, eq: int) -> None:
        b1, b2 = self.model.eq_obj1id[eq], self.model.eq_obj2id[eq]
        rel = self._body_pose(b1).inverse() * self._body_pose(b2)
        self.model.eq_data[eq, 0:3] = 0.0
        self.model.eq_data[eq, 3:6] = rel.translation
        self.model.eq_data[eq, 6:10] = _wxyz(rel.rotation)
        self.data.eq_active[eq] = 1

    def _hold_fixtures(self) -> None:
        """Every part that is not movable held by its fixture where it is now."""
        for eq in self.mj.fixtures.values():
            self._weld_as_is(eq)

    def weld_active(self, gripper: str, handle: str) -> bool:
        return bool(self.data.eq_active[self._weld(gripper, handle)])

    def _weld(self, gripper: str, handle: str) -> int:
        try:
            return self.mj.welds[(gripper, handle)]
        except KeyError:
            raise ProblemError(f"no weld between gripper '{gripper}' and handle '{handle}': welds exist for 'weld' grippers ({', '.join(sorted({g for g, _ in self.mj.welds})) or 'none'}).") from None

    def close_fingers(self, gripper: str) -> None:
        f = self._fingers(gripper)
        self.data.ctrl[list(f.actuators)] = f.closed

    def open_fingers(self, gripper: str) -> None:
        f = self._fingers(gripper)
        self.data.ctrl[list(f.actuators)] = f.open

    def grippers_holding(self, obj: str) -> list[str]:
        """Grippers that hold ``obj`` in the simulation: a weld on one of its handles
        turned on, or fingers commanded closed within :data:`HOLD_REACH` of one of them."""
        out = []
        handles = [h for h in self.mj.handle_sites if self._owner_of(h) == obj]
        for (g, h), eq in self.mj.welds.items():
            if h in handles and self.data.eq_active[eq] and g not in out:
                out.append(g)
        for g, f in self.mj.fingers.items():
            closed = np.allclose(self.data.ctrl[list(f.actuators)], f.closed)
            near = any(np.linalg.norm(self.gripper_pose(g).translation - self.handle_pose(h).translation) < HOLD_REACH
                       for h in handles)
            if closed and near:
                out.append(g)
        return out

    def finger_positions(self, gripper: str) -> np.ndarray:
        """The joint positions of ``gripper``'s fingers, as their encoders read them."""
        f = self._fingers(gripper)
        joints = self.model.actuator_trnid[list(f.actuators), 0]
        return self.data.qpos[self.model.jnt_qposadr[joints]].copy()

    def _owner_of(self, handle: str) -> str:
        body = self.model.site_bodyid[self.mj.handle_sites[handle]]
        owner = next((o for o, b in self.mj.object_bodies.items() if b == body), None)
        return owner if owner is not None else handle.split("/", 1)[0]

    def _fingers(self, gripper: str):
        try:
            return self.mj.fingers[gripper]
        except KeyError:
            raise ProblemError(f"gripper '{gripper}' has no fingers (grippers with fingers: {', '.join(self.mj.fingers) or 'none'}).") from None

    # -------------------------------------------------------------- ground truth
    def _body_pose(self, body: int) -> pin.SE3:
        return _pose(self.data.xpos[body], self.data.xmat[body])

    def object_pose(self, obj: str) -> pin.SE3:
        """The true pose of an object (its root frame) in the world."""
        return self._body_pose(self.mj.object_bodies[obj])

    def gripper_pose(self, gripper: str) -> pin.SE3:
        s = self.mj.gripper_sites[gripper]
        return _pose(self.data.site_xpos[s], self.data.site_xmat[s])

    def handle_pose(self, handle: str) -> pin.SE3:
        s = self.mj.handle_sites[handle]
        return _pose(self.data.site_xpos[s], self.data.site_xmat[s])

    def set_object_pose(self, obj: str, pose: pin.SE3) -> None:
        """Move an object (a perturbation, a model error): at ``pose``, at rest."""
        body = self.mj.object_bodies[obj]
        jnt = self.model.body_jntadr[body]
        adr_q, adr_v = self.model.jnt_qposadr[jnt], self.model.jnt_dofadr[jnt]
        self.data.qpos[adr_q:adr_q + 3] = pose.translation
        self.data.qpos[adr_q + 3:adr_q + 7] = _wxyz(pose.rotation)
        self.data.qvel[adr_v:adr_v + 6] = 0.0
        mujoco.mj_forward(self.model, self.data)
        self._hold_fixtures()

    def set_marker_visible(self, marker: str, visible: bool) -> None:
        """Draw ``marker``'s plate in camera images, or not (an occlusion): a hidden plate
        is moved to a geom group the renderer does not draw."""
        geom = self.mj.marker_geoms[marker]
        self.model.geom_group[geom] = MARKER_GROUP if visible else HIDDEN_GROUP

    # -------------------------------------------------------------- cameras
    def camera_pose(self, camera: str) -> pin.SE3:
        """The camera's optical frame in the world, OpenCV convention (z forward, x right, y down)."""
        c = self.mj.camera_ids[camera]
        return _pose(self.data.cam_xpos[c], self.data.cam_xmat[c]) * OPENCV_TO_MUJOCO_CAMERA

    def render(self, camera: str, depth: bool = False, size: tuple[int, int] | None = None) -> np.ndarray:
        """An image from ``camera`` at its declared resolution (or ``size`` = (width, height)):
        RGB (H, W, 3) uint8, rows top to bottom; or with ``depth`` metres along the optical
        axis (H, W) float32."""
        c = self.mj.camera_ids[camera]
        width, height = size or tuple(int(x) for x in self.model.cam_resolution[c])
        r = self._renderer(width, height, depth)
        r.update_scene(self.data, camera=c)
        return r.render()

    def render_view(self, size: tuple[int, int] = (640, 480), lookat: np.ndarray | None = None, distance: float | None = None,
                    azimuth: float = 135.0, elevation: float = -30.0) -> np.ndarray:
        """An RGB image from a free camera (for videos): aimed at ``lookat`` from ``distance``
        (default: MuJoCo's view of the whole model), ``azimuth``/``elevation`` in degrees."""
        cam = mujoco.MjvCamera()
        mujoco.mjv_defaultFreeCamera(self.model, cam)
        if lookat is not None:
            cam.lookat[:] = lookat
        if distance is not None:
            cam.distance = distance
        cam.azimuth, cam.elevation = azimuth, elevation
        r = self._renderer(size[0], size[1], False)
        r.update_scene(self.data, camera=cam)
        return r.render()

    def _renderer(self, width: int, height: int, depth: bool) -> mujoco.Renderer:
        key = (width, height, depth)
        if key not in self._renderers:
            limit = (int(self.model.vis.global_.offwidth), int(self.model.vis.global_.offheight))
            if width > limit[0] or height > limit[1]:
                raise ProblemError(f"an image of {width}x{height} is larger than the offscreen buffer {limit[0]}x{limit[1]}: "
                                   f"build the model with build_mujoco_model(scene, offscreen=({width}, {height})).")
            r = mujoco.Renderer(self.model, height=height, width=width)
            if depth:
                r.enable_depth_rendering()
            self._renderers[key] = r
        return self._renderers[key]

    def close(self) -> None:
        """Free the offscreen renderers (GL contexts)."""
        for r in self._renderers.values():
            r.close()
        self._renderers.clear()

    def __enter__(self) -> "Simulator":
        return self

    def __exit__(self, *exc) -> None:
        self.close()


def _wrap(delta: np.ndarray, continuous: np.ndarray) -> np.ndarray:
    """Angle differences of continuous joints brought into [-pi, pi)."""
    out = delta.copy()
    out[continuous] = (delta[continuous] + np.pi) % (2 * np.pi) - np.pi
    return out

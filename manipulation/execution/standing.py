"""A standing robot during execution: its balance and its feet, measured in the simulator.

Per segment and per robot that declares ``balance``, from the simulated configuration:

* ``com_margin``: the smallest signed distance (m) from the ground projection of its CoM
  to the edge of its support polygon (the soles' hull, unshrunk, in the first foot's
  frame as the simulator has it): :math:`\\min_i (b_i - n_i^T r_{xy})`, negative outside;
* ``foot_slip_mm``: the largest horizontal displacement of a foot from where it stood at
  the start of the run, and ``foot_tilt_deg`` the largest angle between a sole's normal
  and the vertical;
* ``base_drop``: how far (m) the root has sunk below its height at the start.

The run stops (exit 4) when balance is lost (the CoM's projection leaves the polygon, or
the root sinks by :data:`FALL_DROP` or tilts by :data:`FALL_TILT`: it falls) or when a
foot slips by more than :data:`SLIP_LIMIT`.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field

import numpy as np
import pinocchio as pin

from manipulation.constraints.com import subtree_com

SLIP_LIMIT = 0.005  # m of horizontal foot motion that fails the run
FALL_DROP = 0.15  # m the root may sink before the robot counts as fallen
FALL_TILT = math.radians(30.0)  # of the root's z axis from its start
SAMPLE_EVERY = 10  # updates between two samples of the CoM track (the plot's)


@dataclass
class StanceTrack:
    """One standing robot: its feet, polygon and root, the start poses and the figures of the running segment."""

    robot: str
    foot_frames: tuple[int, ...]
    root_joint: int
    normals: np.ndarray  # (k, 2) outward unit normals of the unshrunk polygon's edges
    offsets: np.ndarray  # (k,)
    polygon: np.ndarray  # (k, 2) its vertices, counter-clockwise, in the first foot's frame
    margin: float  # how far inside the controller keeps the CoM
    feet0: tuple[np.ndarray, ...] = ()
    root0: pin.SE3 | None = None
    com_margin: float = math.inf
    slip: float = 0.0
    tilt: float = 0.0
    drop: float = 0.0
    samples: list = field(default_factory=list)  # [t, x, y] of the CoM's projection, every SAMPLE_EVERY updates

    def summary(self) -> dict[str, float]:
        return {"com_margin": self.com_margin, "foot_slip_mm": 1000 * self.slip, "foot_tilt_deg": math.degrees(self.tilt),
                "base_drop": self.drop}


@dataclass(frozen=True)
class BalanceLost:
    robot: str
    reason: str  # 'fall' | 'balance' | 'foot_slip'
    task: str  # the task of the controller's stack it concerns: com:<robot>, or foot:<frame>
    message: str


def _tilt(R: np.ndarray) -> float:
    """Angle between the frame's z axis and the world's."""
    return float(math.acos(max(-1.0, min(1.0, R[2, 2]))))


class StanceMonitor:
    """The standing robots of a scene, watched from the simulated configuration."""

    def __init__(self, scene, tracks: tuple[StanceTrack, ...]) -> None:
        self.scene = scene
        self.data = scene.model.createData()
        self.com_data = scene.model.createData()
        self.tracks = tracks
        self._updates = 0

    @classmethod
    def of(cls, scene) -> StanceMonitor | None:
        """The monitor of the scene's standing robots (None if none stands)."""
        tracks = []
        for rname, b in scene.balance.items():
            # scene.balance's offsets are shrunk by the margin; the edge itself is what matters here
            tracks.append(StanceTrack(rname, b.foot_frames, b.root_joint, b.normals, b.offsets + b.margin, b.polygon, b.margin))
        return cls(scene, tuple(tracks)) if tracks else None

    def start(self, q_sim: np.ndarray) -> None:
        """The feet and roots where the run starts."""
        pin.framesForwardKinematics(self.scene.model, self.data, q_sim)
        for tr in self.tracks:
            tr.feet0 = tuple(self.data.oMf[f].translation[:2].copy() for f in tr.foot_frames)
            tr.root0 = self.data.oMi[tr.root_joint].copy()

    def begin(self) -> None:
        for tr in self.tracks:
            tr.com_margin, tr.slip, tr.tilt, tr.drop = math.inf, 0.0, 0.0, 0.0

    def update(self, q_sim: np.ndarray, t: float = 0.0) -> BalanceLost | None:
        """Take the figures at ``q_sim`` (time ``t``); what went wrong, if anything."""
        model = self.scene.model
        pin.framesForwardKinematics(model, self.data, q_sim)
        sample = self._updates % SAMPLE_EVERY == 0
        self._updates += 1
        for tr in self.tracks:
            first = self.data.oMf[tr.foot_frames[0]]
            r = first.actInv(subtree_com(model, self.com_data, q_sim, tr.root_joint))[:2]
            margin = float(np.min(tr.offsets - tr.normals @ r))
            if sample:
                tr.samples.append([float(t), float(r[0]), float(r[1])])
            slips = [float(np.linalg.norm(self.data.oMf[f].translation[:2] - p0)) for f, p0 in zip(tr.foot_frames, tr.feet0)]
            tilts = [_tilt(self.data.oMf[f].rotation) for f in tr.foot_frames]
            root = self.data.oMi[tr.root_joint]
            drop = float(tr.root0.translation[2] - root.translation[2])
            turned = float(np.linalg.norm(pin.log3(tr.root0.rotation.T @ root.rotation)[:2]))
            tr.com_margin, tr.slip = min(tr.com_margin, margin), max(tr.slip, max(slips))
            tr.tilt, tr.drop = max(tr.tilt, max(tilts)), max(tr.drop, drop)
            if drop > FALL_DROP or turned > FALL_TILT:
                return BalanceLost(tr.robot, "fall", f"com:{tr.robot}", f"robot '{tr.robot}' fell: its root sank {100 * drop:.0f} cm and tilted "
                                   f"{math.degrees(turned):.0f} deg")
            if margin < 0.0:
                return BalanceLost(tr.robot, "balance", f"com:{tr.robot}", f"robot '{tr.robot}' lost its balance: the ground projection of its "
                                   f"centre of mass left the support polygon by {1000 * -margin:.1f} mm")
            k = int(np.argmax(slips))
            if slips[k] > SLIP_LIMIT:
                foot = model.frames[tr.foot_frames[k]].name
                return BalanceLost(tr.robot, "foot_slip", f"foot:{foot}", f"foot '{foot}' of robot '{tr.robot}' slipped {1000 * slips[k]:.1f} mm "
                                   f"(at most {1000 * SLIP_LIMIT:.0f} mm)")
        return None

    def summary(self) -> dict[str, dict[str, float]]:
        return {tr.robot: tr.summary() for tr in self.tracks}

    def tracks_dict(self) -> dict[str, dict]:
        """Per robot, the CoM track and its support polygon (the report's ``trace.stance``)."""
        return {tr.robot: {"frame": self.scene.model.frames[tr.foot_frames[0]].name, "polygon": tr.polygon.tolist(),
                           "margin": tr.margin, "com": tr.samples} for tr in self.tracks}

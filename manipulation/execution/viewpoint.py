"""Where to look from: a robot configuration from which some camera of the scene sees an
object the recovery could not find (``recovery.py``, step 2).

An object in doubt that no camera saw at rest, neither where the robot stopped nor from
where the run started, may still be in plain view of a camera the robot's own arm hides
it from (one fixed camera over the UR3's table, the arm's forearm between it and a box
near the base), or within reach of a wrist camera pointed the right way. The robot knows
its geometry, its joints and its cameras, and where the object was last estimated: it
draws arm configurations, keeps those from which a camera would see one of the object's
markers there (:class:`~manipulation.scene.visibility.VisibilityChecker`: in the image,
turned towards the camera, large enough to read, no geometry on the line of sight), and
takes the collision-free one closest to where the arm is. The recovery moves there, with
the same collision-checked motion as its other moves, and looks again.

The draws: Gaussian steps from the current joints at a few scales (a small move first)
and uniform draws within the joint limits (a view the current pose is far from), on the
robot's one-degree-of-freedom joints with finite limits, the fingers left as they are.
"""

from __future__ import annotations

from collections.abc import Callable

import numpy as np
import pinocchio as pin

from manipulation.scene.visibility import VisibilityChecker

DRAWS = 400  # candidate configurations per search
SCALES = (0.15, 0.4, 1.0)  # rad, standard deviations of the steps from the current joints
UNIFORM = 0.25  # share of the draws uniform within the joint limits
# a view the detector reads: the marker's normal within 1.25 rad (72 deg) of the line of
# sight (the UR3's fixed camera reads the box's top at 58 deg near the robot's base; the
# foreshortening is what the shortest side below measures), 20 pixels inside the image
# (the estimate is a few centimetres off), its image's shortest side 11 pixels (1.8
# pixels per cell of a 4x4 code with its border, what the recovery's upsampled search
# still reads: the UR3's box near the robot's base is 13.4 pixels in its fixed camera)
MAX_ANGLE, MARGIN_PX, MIN_SIDE_PX = 1.25, 20.0, 11.0


def moving_joints(scene) -> np.ndarray:
    """Indices in q of the robot joints a look may move: one configuration variable, finite
    limits, not a finger of a gripper."""
    model = scene.model
    fingers = {j for g in scene.grippers.values() if not isinstance(g.hold, str) for j in g.hold.joints}
    robot = scene.robot_slice()
    out = []
    for j in range(1, model.njoints):
        joint = model.joints[j]
        i = joint.idx_q
        if joint.nq != 1 or not robot.start <= i < robot.stop or model.names[j] in fingers:
            continue
        if np.isfinite(model.lowerPositionLimit[i]) and np.isfinite(model.upperPositionLimit[i]) \
                and model.upperPositionLimit[i] - model.lowerPositionLimit[i] < 1e6:
            out.append(i)
    return np.asarray(out, dtype=int)


class Viewpoints:
    """Searches for a configuration from which an object is seen (module docstring)."""

    def __init__(self, scene) -> None:
        self.scene = scene
        self.joints = moving_joints(scene)
        self._checkers: dict[tuple[str, str], VisibilityChecker] = {}
        self.data = scene.model.createData()

    def _views(self, obj: str) -> list[VisibilityChecker]:
        """A checker per (camera, marker of ``obj``)."""
        out = []
        for cam in self.scene.cameras:
            for name, mk in self.scene.markers.items():
                if mk.owner == obj:
                    key = (cam, name)
                    if key not in self._checkers:
                        self._checkers[key] = VisibilityChecker(self.scene, cam, name, MAX_ANGLE, MARGIN_PX, MIN_SIDE_PX)
                    out.append(self._checkers[key])
        return out

    def sees(self, q: np.ndarray, objects: tuple[str, ...]) -> bool:
        """Whether at ``q`` some camera sees a marker of each of ``objects``."""
        pin.framesForwardKinematics(self.scene.model, self.data, q)
        return all(any(c(self.data).visible for c in self._views(o)) for o in objects)

    def search(self, q: np.ndarray, where: dict[str, pin.SE3], free: Callable[[np.ndarray], bool],
               rng: np.random.Generator) -> np.ndarray | None:
        """A configuration (``q`` with other robot joints) from which every object of
        ``where`` (at the pose given) is seen and that ``free`` accepts, the closest to
        ``q`` in joint space (the largest joint move) of :data:`DRAWS` draws; None if none is."""
        if not self.joints.size or not where:
            return None
        base = q.copy()
        for obj, pose in where.items():
            i = self.scene.objects[obj].idx_q
            base[i:i + 7] = pin.SE3ToXYZQUAT(pose)
        lo = self.scene.model.lowerPositionLimit[self.joints]
        hi = self.scene.model.upperPositionLimit[self.joints]
        now = base[self.joints]
        uniform = rng.random(DRAWS) < UNIFORM
        scales = np.asarray(SCALES)[rng.integers(len(SCALES), size=DRAWS)]
        steps = now + rng.normal(size=(DRAWS, self.joints.size)) * scales[:, None]
        draws = np.where(uniform[:, None], lo + rng.random((DRAWS, self.joints.size)) * (hi - lo), np.clip(steps, lo, hi))
        order = np.argsort(np.max(np.abs(draws - now), axis=1))
        objects = tuple(where)
        for k in order:
            candidate = base.copy()
            candidate[self.joints] = draws[k]
            if self.sees(candidate, objects) and free(candidate):
                return candidate
        return None

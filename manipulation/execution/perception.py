"""What the executor sees: each camera rendered at its rate, markers detected and
filtered, and turned into object poses,

.. math:: {}^oM_{\\mathrm{object}} = {}^oM_{\\mathrm{marker}}\\;({}^{\\mathrm{object}}M_{\\mathrm{marker}})^{-1}

A camera on a robot link is placed by forward kinematics on the simulated joints (what
a real robot knows), a fixed one where the problem declares it. Only the objects a
segment tracks are filtered, so the lost-marker policy applies to the markers the
running transition task needs, not to an object lying out of view meanwhile.

A tracked marker not detected in any image while the robot's own body is on the line
of sight of every camera that has it in view (``occlusion.py``) is known to be hidden:
its filter holds the estimate without spending ``execution.hold_time`` (an arm reaching
over a box hides its top marker from a fixed camera for as long as it takes). Hidden
by anything else, the lost-marker policy applies."""

from __future__ import annotations

import dataclasses
import time
from collections.abc import Callable
from dataclasses import dataclass, field

import numpy as np
import pinocchio as pin

from manipulation.execution.occlusion import RobotOcclusion
from manipulation.vision import FilterSettings, Intrinsics, MarkerDetector, PoseFilter

VIEW_SLACK = 100  # pixels outside the image where an expected marker may still be seen
HEIGHT_GATE = 0.03  # m: a marker seen this close to the height the model gives it is taken to keep that height
MIN_ELEVATION = 0.25  # rad: a line of sight flatter than this says little about height


def along_the_ray_to_height(camera: np.ndarray, seen: pin.SE3, height: float) -> pin.SE3:
    """``seen`` (a marker's world pose from one image) moved along the line of sight from
    ``camera`` until its position is at ``height``; as seen when the ray is too flat or
    the measured height is more than :data:`HEIGHT_GATE` from it.

    The pose of a small marker from one image is least certain along the line of sight
    (its distance comes from its apparent size: a 32 mm marker at 0.7 m is 26 pixels
    wide, and 0.6 px on its corners is 1.7 cm of depth), far less across it. An object
    that nobody holds rests where it is, on its support: its height is the model's, so
    the position along the ray is taken where the ray meets that height,
    :math:`p' = c + s\\,(p - c)`, :math:`s = (h - c_z)/(p_z - c_z)`."""
    p = seen.translation
    d = p - camera
    if abs(p[2] - height) > HEIGHT_GATE or abs(d[2]) < np.sin(MIN_ELEVATION) * np.linalg.norm(d):
        return seen
    s = (height - camera[2]) / d[2]
    return pin.SE3(seen.rotation, camera + s * d)


@dataclass
class CameraFeed:
    name: str
    frame_id: int
    on_robot: bool
    period: float
    detector: MarkerDetector
    next_time: float = 0.0


@dataclass
class PerceptionStats:
    frames: int = 0  # images rendered
    skipped: int = 0  # frames not rendered: no marker expected in the field of view
    detections: int = 0  # marker observations accepted into a filter
    render_s: float = 0.0
    detect_s: float = 0.0


@dataclass
class Perception:
    """Cameras and filters of a scene; ``update`` is called every control step."""

    scene: object
    sim: object
    settings: FilterSettings
    feeds: list[CameraFeed]
    markers: dict[str, list[tuple[str, pin.SE3]]]  # object -> [(marker, marker in object)]
    filters: dict[str, PoseFilter] = field(default_factory=dict)
    estimates: dict[str, pin.SE3] = field(default_factory=dict)  # object -> last filtered pose (vision or hold)
    sources: dict[str, str] = field(default_factory=dict)  # object -> where its estimate comes from: vision, hold, model
    stats: PerceptionStats = field(default_factory=PerceptionStats)
    occlusion: RobotOcclusion | None = None
    # objects watched, not tracked: where each was seen in the last frame that saw it
    # (``update``'s ``watched``), their filters never losing a marker
    glimpses: dict[str, pin.SE3] = field(default_factory=dict)
    # object -> the size of a pixel (m) at its marker in the image its glimpse is from: how
    # finely that view measures where it lies
    glimpse_pixels: dict[str, float] = field(default_factory=dict)
    watch_filters: dict[str, PoseFilter] = field(default_factory=dict)
    held: set[str] = field(default_factory=set)  # objects a gripper holds (the executor keeps it up to date)
    # search the whole image upsampled for an expected marker not found (the recovery's
    # looks, the robot still: MarkerDetector.detect's ``thorough``)
    thorough: bool = False
    # (camera, time, image, observations) of every image rendered: a recording of the run
    on_image: Callable[[str, float, np.ndarray, dict], None] | None = None

    @classmethod
    def of(cls, scene, sim) -> "Perception":
        feeds = []
        for cam in scene.cameras.values():
            K = Intrinsics.from_mujoco(sim.model, sim.mj.camera_ids[cam.name])
            feeds.append(CameraFeed(cam.name, cam.frame_id, cam.parent is not None, 1.0 / cam.rate,
                                    MarkerDetector(scene.markers.values(), K)))
        markers: dict[str, list[tuple[str, pin.SE3]]] = {}
        for mk in scene.markers.values():
            if mk.owner in scene.objects:
                markers.setdefault(mk.owner, []).append((mk.name, scene.model.frames[mk.frame_id].placement.copy()))
        settings = FilterSettings.from_execution(scene.problem.execution)
        return cls(scene, sim, settings, feeds, markers, occlusion=RobotOcclusion(scene))

    def can_see(self, obj: str) -> bool:
        return bool(self.feeds) and obj in self.markers

    def start_tracking(self, obj: str) -> None:
        """Forget what was seen of ``obj``: it has moved since (grasped, carried, released)."""
        for name, _ in self.markers.get(obj, []):
            self.filters[name] = PoseFilter(name, self.settings)
        self.estimates.pop(obj, None)
        self.sources[obj] = "model"

    def update(self, t: float, q: np.ndarray, data: pin.Data, model_poses: dict[str, pin.SE3],
               tracked: tuple[str, ...], watched: tuple[str, ...] = ()) -> dict[str, pin.SE3]:
        """Object poses measured for the ``tracked`` objects (filtered; held while lost
        as the policy says), given the composite ``q`` whose kinematics are in ``data``.
        Raises :class:`~manipulation.vision.MarkerLost` as the policy says. ``watched``:
        objects no task needs, looked for in the same images (:attr:`glimpses`: where a
        frame saw them; not seeing them is no loss)."""
        due = [f for f in self.feeds if t + 1e-9 >= f.next_time]
        tracked = tuple(o for o in tracked if o in self.markers)
        watched = tuple(o for o in watched if o in self.markers and o not in tracked)
        if not due or not (tracked or watched):
            return {o: self.estimates[o] for o in tracked if o in self.estimates}
        seen: dict[str, pin.SE3] = {}
        best: dict[str, float] = {}
        pixel: dict[str, float] = {}  # marker -> size of a pixel at it (m) in the image it was seen in
        looked: list[tuple[CameraFeed, pin.SE3]] = []  # the cameras that rendered, where they were
        # where each marker should be: searched there first, in a window of the image
        expected = {name: self.estimates.get(obj, model_poses[obj]) * in_object
                    for obj in tracked + watched for name, in_object in self.markers[obj]}
        # what nobody holds keeps the height the model gives it (along_the_ray_to_height)
        model_markers = {name: model_poses[obj] * in_object for obj in tracked + watched
                         if obj not in self.held for name, in_object in self.markers[obj]}
        for f in due:
            while f.next_time <= t + 1e-9:
                f.next_time += f.period
            T_wc = data.oMf[f.frame_id] if f.on_robot else self.sim.camera_pose(f.name)
            if not any(f.detector.intrinsics.sees(T_wc.actInv(M.translation), margin=-VIEW_SLACK) for M in expected.values()):
                self.stats.skipped += 1
                continue  # no marker can be in this image: not worth rendering it
            t0 = time.perf_counter()
            image = self.sim.render(f.name)
            t1 = time.perf_counter()
            observations = f.detector.detect(image, T_wc, expected, thorough=self.thorough)
            looked.append((f, T_wc))
            self.stats.frames += 1
            self.stats.render_s += t1 - t0
            self.stats.detect_s += time.perf_counter() - t1
            if self.on_image is not None:
                self.on_image(f.name, t, image, observations)
            for name, obs in observations.items():
                if obs.distance < best.get(name, np.inf):
                    height = model_markers[name].translation[2] if name in model_markers else None
                    seen[name] = obs.world_marker if height is None else \
                        along_the_ray_to_height(T_wc.translation, obs.world_marker, height)
                    best[name] = obs.distance
                    pixel[name] = obs.distance / f.detector.intrinsics.fy
        for obj in tracked:
            poses = []
            for name, in_object in self.markers[obj]:
                model_marker = model_poses[obj] * in_object
                hidden = name not in seen and self._robot_hides(data, looked, expected[name], name)
                estimate = self.filters.setdefault(name, PoseFilter(name, self.settings)).update(
                    t, seen.get(name), model_marker, explained=hidden)
                if estimate.source != "model":
                    poses.append((estimate.pose * in_object.inverse(), estimate.source))
                    self.stats.detections += estimate.source == "vision"
            # a marker seen now wins over one held from an earlier frame
            poses.sort(key=lambda p: p[1] != "vision")
            if poses:
                self.estimates[obj], self.sources[obj] = poses[0]
            else:
                self.estimates.pop(obj, None)
                self.sources[obj] = "model"
        if looked:
            self._glimpse(t, watched, seen, model_poses, pixel)
        return {o: self.estimates[o] for o in tracked if o in self.estimates}

    def _glimpse(self, t: float, watched: tuple[str, ...], seen: dict[str, pin.SE3], model_poses: dict[str, pin.SE3],
                 pixel: dict[str, float]) -> None:
        """Where this frame saw each watched object (outliers gated as for the tracked ones)."""
        quiet = dataclasses.replace(self.settings, marker_lost="model")
        for obj in watched:
            self.glimpses.pop(obj, None)
            self.glimpse_pixels.pop(obj, None)
            for name, in_object in self.markers[obj]:
                f = self.watch_filters.setdefault(name, PoseFilter(name, quiet))
                estimate = f.update(t, seen.get(name), model_poses[obj] * in_object)
                if estimate.source == "vision":
                    self.glimpses[obj] = estimate.pose * in_object.inverse()
                    if name in pixel:
                        self.glimpse_pixels[obj] = pixel[name]

    def forget_glimpses(self, obj: str) -> None:
        """``obj`` has moved as planned (grasped, carried, released): watch it afresh."""
        self.glimpses.pop(obj, None)
        self.glimpse_pixels.pop(obj, None)
        for name, _ in self.markers.get(obj, []):
            self.watch_filters.pop(name, None)

    def _robot_hides(self, data: pin.Data, looked: list[tuple[CameraFeed, pin.SE3]], marker: pin.SE3, name: str) -> bool:
        """Whether the robot is on the line of sight of every camera that rendered with the
        marker expected at ``marker`` in its view (at least one)."""
        if self.occlusion is None:
            return False
        size = self.scene.markers[name].size
        in_view = [T for f, T in looked if f.detector.intrinsics.sees(T.actInv(marker.translation))]
        return bool(in_view) and all(self.occlusion.hides(data, T, marker, size) for T in in_view)

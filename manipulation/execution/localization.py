r"""Localizing a part that is not movable before its task is planned: the cameras look at
its markers from where the robot stands, and the part's pose is fitted to every marker
corner seen.

Per image, the corners of every marker seen are pixels :math:`u_{mk}`, and the model puts
them on the part at :math:`c^o_{mk} = T_{om} s_k` (:math:`s_k = (\pm s/2, \pm s/2, 0)`).
The part's pose in the camera is the one PnP problem over all of them,
:math:`\min_T \sum_{mk} \lVert \pi(K\,T\,c^o_{mk}) - u_{mk} \rVert^2` (Levenberg-Marquardt
from the model's pose), so that markers far apart fix the part's rotation and distance
by where they appear, far better than one marker's own pose does (a marker 23 px wide
at 1.2 m gives its distance to 5 %, and its rotation to about a degree: 4 mm at 23 cm
from it). Each image is fitted alone first; images whose fit lies farther than :data:`OUTLIER`
from the median fit (position and angle) are rejected; then one pose is refined over the
corners of every image kept, from every camera (Gauss-Newton on the summed squared
reprojection errors in pixels, the pose perturbed as :math:`T \exp(\delta)`): a pixel
weighs the same in every camera, so the nearer camera, whose pixels span less of the
part, counts for more. Images of a still scene are alike: several frames guard against
a bad detection rather than average noise away.
"""

from __future__ import annotations

import dataclasses
from dataclasses import dataclass

import cv2
import numpy as np
import pinocchio as pin

from manipulation.vision import Intrinsics, MarkerDetector
from manipulation.vision.markers import marker_corners

FRAMES = 3  # images per camera
OUTLIER = (0.01, np.radians(2.0))  # m, rad from the median fit


@dataclass(frozen=True)
class Localization:
    """The measured pose of a part, from how many fits (frames x cameras) of how many."""

    obj: str
    pose: pin.SE3
    fits: int
    rejected: int
    markers: int  # the most markers seen in one image

    def to_dict(self, model: pin.SE3) -> dict:
        dp = float(np.linalg.norm(self.pose.translation - model.translation))
        da = float(np.linalg.norm(pin.log3(model.rotation.T @ self.pose.rotation)))
        return {"object": self.obj, "xyz_quat": pin.SE3ToXYZQUAT(self.pose).tolist(), "fits": self.fits,
                "rejected": self.rejected, "markers": self.markers, "moved_from_model_m": dp,
                "turned_from_model_rad": da}


def fixed_parts_with_markers(scene) -> tuple[str, ...]:
    """The objects that are not movable and carry a marker: those a run localizes."""
    with_markers = {mk.owner for mk in scene.markers.values()}
    return tuple(o for o in scene.objects if not scene.problem.objects[o].movable and o in with_markers)


def localize(scene, sim, q: np.ndarray, obj: str, frames: int = FRAMES) -> Localization | None:
    """The pose of ``obj`` seen from the robot at ``q`` (the simulated joints), or
    ``None`` when no camera sees any of its markers."""
    data = scene.model.createData()
    pin.framesForwardKinematics(scene.model, data, q)
    markers = {mk.name: mk for mk in scene.markers.values() if mk.owner == obj}
    model_pose = scene.object_pose(q, obj)
    expected = {n: model_pose * scene.model.frames[mk.frame_id].placement for n, mk in markers.items()}
    fits, most = [], 0
    for cam in scene.cameras.values():
        K = Intrinsics.from_mujoco(sim.model, sim.mj.camera_ids[cam.name])
        detector = MarkerDetector(markers.values(), K, "edges")
        T_wc = data.oMf[cam.frame_id] if cam.parent is not None else sim.camera_pose(cam.name)
        for _ in range(frames):
            seen = detector.detect(sim.render(cam.name), T_wc, expected)
            fit = _fit(scene, markers, seen, T_wc, K.K, model_pose) if seen else None
            if fit is not None:
                most = max(most, len(seen))
                fits.append((fit[0], _View(fit[1], fit[2], T_wc.inverse(), K.K)))
    if not fits:
        return None
    kept = _inliers([f for f, _ in fits])
    views = [v for f, v in fits if any(f is k for k in kept)]
    return Localization(obj, _refine(_median(kept), views), len(fits), len(fits) - len(kept), most)


@dataclass(frozen=True)
class _View:
    """The corners seen in one image: on the part (n, 3), in pixels (n, 2), and the camera."""

    local: np.ndarray
    pixels: np.ndarray
    T_cw: pin.SE3
    K: np.ndarray


def _reprojection(T_wo: pin.SE3, views: list[_View]) -> np.ndarray:
    out = []
    for v in views:
        T = v.T_cw * T_wo
        p = v.local @ T.rotation.T + T.translation
        uv = p @ v.K.T
        out.append((uv[:, :2] / uv[:, 2:3] - v.pixels).ravel())
    return np.concatenate(out)


def _refine(T_wo: pin.SE3, views: list[_View], iterations: int = 15) -> pin.SE3:
    """Gauss-Newton on the reprojection errors of every view (module docstring)."""
    eps = 1e-6
    for _ in range(iterations):
        r = _reprojection(T_wo, views)
        J = np.column_stack([(_reprojection(T_wo * pin.exp6(eps * e), views) - r) / eps for e in np.eye(6)])
        step = np.linalg.lstsq(J, -r, rcond=None)[0]
        T_wo = T_wo * pin.exp6(step)
        if np.linalg.norm(step) < 1e-9:
            break
    return T_wo


def _fit(scene, markers: dict, seen: dict, T_wc: pin.SE3, K: np.ndarray,
         guess: pin.SE3) -> tuple[pin.SE3, np.ndarray, np.ndarray] | None:
    """The part's world pose from the corners of the markers ``seen`` in one image (one
    PnP over all of them, from ``guess``), with the corners on the part and in pixels;
    ``None`` if it does not converge."""
    local, pixels = [], []
    for name, obs in seen.items():
        mk = markers[name]
        on_part = scene.model.frames[mk.frame_id].placement  # the marker on the part's root
        local.append(marker_corners(mk.size) @ on_part.rotation.T + on_part.translation)
        pixels.append(obs.corners)
    start = T_wc.actInv(guess) if len(seen) > 1 else next(iter(seen.values())).camera_marker * \
        scene.model.frames[markers[next(iter(seen))].frame_id].placement.inverse()
    rvec, tvec = cv2.Rodrigues(start.rotation)[0], start.translation.reshape(3, 1).copy()
    ok, rvec, tvec = cv2.solvePnP(np.vstack(local), np.vstack(pixels).astype(float), K, None, rvec, tvec,
                                  useExtrinsicGuess=True, flags=cv2.SOLVEPNP_ITERATIVE)
    if not ok:
        return None
    return T_wc * pin.SE3(cv2.Rodrigues(rvec)[0], tvec.reshape(3)), np.vstack(local), np.vstack(pixels).astype(float)


def _inliers(fits: list[pin.SE3]) -> list[pin.SE3]:
    centre = _median(fits)
    kept = [M for M in fits if np.linalg.norm(M.translation - centre.translation) <= OUTLIER[0]
            and np.linalg.norm(pin.log3(centre.rotation.T @ M.rotation)) <= OUTLIER[1]]
    return kept or [centre]


def _median(fits: list[pin.SE3]) -> pin.SE3:
    """The fit nearest to the coordinate-wise median of the positions."""
    p = np.median([M.translation for M in fits], axis=0)
    return min(fits, key=lambda M: float(np.linalg.norm(M.translation - p)))


def measured_scene(scene, poses: dict[str, pin.SE3]):
    """``scene`` with the init (and goal) poses of the localized parts replaced by the
    measured ones: the world a re-plan starts from."""
    q_init, q_goal = scene.q_init.copy(), scene.q_goal.copy()
    for obj, pose in poses.items():
        i = scene.objects[obj].idx_q
        q_init[i:i + 7] = q_goal[i:i + 7] = pin.SE3ToXYZQUAT(pose)
    return dataclasses.replace(scene, q_init=q_init, q_goal=q_goal)

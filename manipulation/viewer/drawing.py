"""The scene drawn in a viser scene tree, posed at a configuration.

Nodes, by group (each group's visibility toggles together): ``/robots``, ``/objects``,
``/environment`` (one mesh per geometry object, posed at its world placement
:math:`{}^oM_g(q)`), ``/frames`` (grippers and handles as axes), ``/surfaces`` (contact
polygons, filled, on their body's frame), ``/cameras`` (frusta on the optical frames) and,
for a run, ``/ghost`` (the robots and objects at the planned configuration,
translucent)."""

from __future__ import annotations

from dataclasses import dataclass, field

import numpy as np
import pinocchio as pin

from manipulation.scene.builder import Scene
from manipulation.viewer.meshes import BodyMesh, scene_meshes

COLOURS = {"robot": (170, 175, 190), "object": (235, 140, 40), "environment": (150, 125, 100)}
GHOST_COLOUR = (60, 130, 255)
GHOST_OPACITY = 0.3
SURFACE_COLOUR = (40, 170, 80)
SURFACE_LIFT = 1e-3  # m along the normal, so a surface shows above the face it lies on
FRAME_AXES = (0.05, 0.003)  # length, radius (m)
FRUSTUM_SCALE = 0.06
GROUPS = ("robots", "objects", "environment", "frames", "surfaces", "cameras")
MOVING_KINDS = ("robot", "object")


def wxyz(rotation: np.ndarray) -> np.ndarray:
    q = pin.Quaternion(rotation)
    return np.array([q.w, q.x, q.y, q.z])


def _fan(n: int) -> np.ndarray:
    return np.array([[0, k, k + 1] for k in range(1, n - 1)], dtype=np.uint32)


@dataclass
class _Layer:
    """One copy of the moving meshes (the scene itself, or the ghost)."""

    prefix: str
    handles: dict[int, object] = field(default_factory=dict)  # geometry index -> mesh handle


class SceneDrawing:
    """Adds the scene's nodes to ``server.scene`` and poses them with :meth:`pose`."""

    def __init__(self, server, scene: Scene, ghost: bool = False) -> None:
        self.server = server
        self.scene = scene
        self.data = scene.model.createData()
        self.gdata = pin.GeometryData(scene.geom)
        self.meshes = scene_meshes(scene)
        self._light()
        self.main = _Layer("")
        self.ghost = _Layer("/ghost") if ghost else None
        self.posed: list[tuple[int, object, str]] = []  # (pinocchio frame id, node posed at it, group)
        self._add_meshes(self.main, opacity=None)
        if self.ghost is not None:
            self._add_meshes(self.ghost, opacity=GHOST_OPACITY)
        self._add_frames()
        self._add_surfaces()
        self._add_cameras()

    # ------------------------------------------------------------ building
    def _light(self) -> None:
        # lights rather than viser's default image-based lighting: its HDR image loads
        # asynchronously (seconds in a software-rendered browser, the scene drawn pale
        # meanwhile), lights draw the same from the first frame, live and recorded
        scene = self.server.scene
        scene.configure_environment_map(None)
        scene.add_light_hemisphere("/lights/sky", sky_color=(255, 255, 255), ground_color=(90, 90, 100), intensity=1.6)
        scene.add_light_directional("/lights/sun", intensity=1.4, position=(1.0, -1.0, 3.0))

    def _add_meshes(self, layer: _Layer, opacity: float | None) -> None:
        for b in self.meshes:
            if layer is self.ghost and b.kind not in MOVING_KINDS:
                continue
            colour = GHOST_COLOUR if layer is self.ghost else COLOURS[b.kind]
            layer.handles[b.index] = self.server.scene.add_mesh_simple(
                self._node(layer, b), b.mesh.vertices, b.mesh.faces, color=colour, opacity=opacity,
                cast_shadow=False, receive_shadow=False)

    @staticmethod
    def _node(layer: _Layer, b: BodyMesh) -> str:
        return f"{layer.prefix}/{b.kind if b.kind == 'environment' else b.kind + 's'}/{b.name}"

    def _add_frames(self) -> None:
        length, radius = FRAME_AXES
        for name, g in self.scene.grippers.items():
            node = self.server.scene.add_frame(f"/frames/grippers/{name}", axes_length=length, axes_radius=radius)
            self.posed.append((g.frame_id, node, "frames"))
        for name, h in self.scene.handles.items():
            node = self.server.scene.add_frame(f"/frames/handles/{name}", axes_length=0.6 * length, axes_radius=radius)
            self.posed.append((h.frame_id, node, "frames"))

    def _add_surfaces(self) -> None:
        for name, s in self.scene.surfaces.items():
            node = f"/surfaces/{name}"
            frame = self.server.scene.add_frame(node, show_axes=False)
            vertices = s.vertices + SURFACE_LIFT * s.normal
            self.server.scene.add_mesh_simple(f"{node}/polygon", vertices.astype(np.float32), _fan(len(vertices)),
                                              color=SURFACE_COLOUR, opacity=0.6, side="double",
                                              cast_shadow=False, receive_shadow=False)
            self.posed.append((s.frame_id, frame, "surfaces"))

    def _add_cameras(self) -> None:
        for name, c in self.scene.cameras.items():
            w, h = c.resolution
            node = self.server.scene.add_camera_frustum(f"/cameras/{name}", fov=c.fovy, aspect=w / h,
                                                        scale=FRUSTUM_SCALE, color=(200, 40, 40), thickness=0.002)
            self.posed.append((c.frame_id, node, "cameras"))

    # ------------------------------------------------------------ posing
    def _place(self, handle, placement: pin.SE3) -> None:
        handle.position = placement.translation
        handle.wxyz = wxyz(placement.rotation)

    def _pose_layer(self, layer: _Layer, q: np.ndarray, moving_only: bool) -> None:
        pin.framesForwardKinematics(self.scene.model, self.data, q)
        pin.updateGeometryPlacements(self.scene.model, self.data, self.scene.geom, self.gdata)
        for b in self.meshes:
            handle = layer.handles.get(b.index)
            if handle is not None and (not moving_only or b.kind in MOVING_KINDS):
                self._place(handle, self.gdata.oMg[b.index])

    def pose(self, q: np.ndarray, ghost_q: np.ndarray | None = None, first: bool = False) -> None:
        """Every node at configuration ``q``; the ghost (if any) at ``ghost_q``. The
        environment does not move: it is posed on the ``first`` call only."""
        with self.server.atomic():
            if self.ghost is not None and ghost_q is not None:
                self._pose_layer(self.ghost, ghost_q, moving_only=True)
            self._pose_layer(self.main, q, moving_only=not first)
            for fid, node, _ in self.posed:
                self._place(node, self.data.oMf[fid])

    def set_group_visible(self, group: str, visible: bool) -> None:
        """Show or hide one of :data:`GROUPS` (the ghost follows the robots and objects)."""
        kind = {"robots": "robot", "objects": "object", "environment": "environment"}.get(group)
        if kind is not None:
            layers = [self.main] + ([self.ghost] if self.ghost is not None else [])
            for layer in layers:
                for b in self.meshes:
                    if b.kind == kind and b.index in layer.handles:
                        layer.handles[b.index].visible = visible
            return
        for _, node, node_group in self.posed:
            if node_group == group:
                node.visible = visible

"""``manip view FILE --export out.html``: one self-contained page that plays without a
server.

viser records the scene's messages (``ViserServer.get_scene_serializer``) with sleeps
between frames, and ``StateSerializer.as_html`` writes its own client with the recording
embedded (base64), which plays it in a loop with a play/pause bar and a time scrubber.
Only the 3D scene is recorded, not the control panel: the current segment's transition
and state are drawn as a label in the scene instead, and the constraint graph is left
out."""

from __future__ import annotations

from pathlib import Path

import numpy as np

from manipulation.io import write_atomic
from manipulation.viewer.app import Viewer
from manipulation.viewer.sources import ViewInput

EXPORT_FPS = 20.0


def _label_text(viewer: Viewer, t: float) -> str:
    text = viewer.texts[viewer.timeline.segment_at(t)]
    return f"segment {text.index + 1}/{text.count} · {text.transition}\nin {text.containing} · t = {t:.1f} s"


def _label_position(viewer: Viewer) -> np.ndarray:
    pts = np.array([viewer.drawing.gdata.oMg[b.index].translation for b in viewer.drawing.meshes])
    return np.array([np.median(pts[:, 0]), np.median(pts[:, 1]), pts[:, 2].max() + 0.15])


def export_html(server, view: ViewInput, path: str | Path, fps: float = EXPORT_FPS) -> int:
    """Write the page to ``path`` (atomically); returns the number of frames recorded.
    ``server`` is a ``viser.ViserServer`` that nobody else draws on."""
    viewer = Viewer(server, view, camera_images=False)  # the control panel is not recorded
    try:
        serializer = server.get_scene_serializer()
        if viewer.timeline is None:
            frames = 1
        else:
            label = server.scene.add_label("/status", _label_text(viewer, 0.0), position=_label_position(viewer),
                                           anchor="bottom-center")
            times = np.append(np.arange(0.0, viewer.timeline.duration, 1.0 / fps), viewer.timeline.duration)
            for t in times:
                viewer.show(float(t))
                label.text = _label_text(viewer, float(t))
                serializer.insert_sleep(1.0 / fps)
            frames = len(times)
        write_atomic(path, serializer.as_html())
    finally:
        viewer.close()
    return frames

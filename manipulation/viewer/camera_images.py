"""The problem's cameras rendered by MuJoCo at the configuration the viewer shows (the
plan's, or a run's simulated one): what each camera sees there.

Neither plans nor reports store images, so these are rendered again from the
configuration, by the same MuJoCo model and renderer the executor's cameras use; finger
joints are not part of the configuration and are drawn open. Rendering runs in a thread
of its own (a GL context belongs to the thread that made it), and only the latest
requested configuration is rendered: a slider dragged fast skips the ones in between."""

from __future__ import annotations

import threading
from collections.abc import Callable

import numpy as np

from manipulation.scene.builder import Scene

IMAGE_WIDTH = 320  # px of the images sent to the browser (the aspect of each camera kept)


def _downscaled(image: np.ndarray, width: int = IMAGE_WIDTH) -> np.ndarray:
    """Every k-th pixel, k the smallest stride that brings the width to ``width`` or less."""
    stride = max(1, int(np.ceil(image.shape[1] / width)))
    return np.ascontiguousarray(image[::stride, ::stride])


class CameraImages:
    """Renders every camera of ``scene`` at the configurations given to :meth:`request`
    and hands the images to ``on_images``; ``on_error`` gets a sentence when MuJoCo
    cannot render here (no GL), and rendering stops."""

    def __init__(self, scene: Scene, on_images: Callable[[dict[str, np.ndarray]], None],
                 on_error: Callable[[str], None]) -> None:
        self.scene = scene
        self.on_images = on_images
        self.on_error = on_error
        self._wanted: np.ndarray | None = None
        self._lock = threading.Lock()
        self._wake = threading.Event()
        self._stop = False
        self._thread = threading.Thread(target=self._run, name="manip-view-cameras", daemon=True)
        self._thread.start()

    def request(self, q: np.ndarray) -> None:
        with self._lock:
            self._wanted = np.array(q, dtype=float)
        self._wake.set()

    def _next(self) -> np.ndarray | None:
        with self._lock:
            q, self._wanted = self._wanted, None
            self._wake.clear()
        return q

    def _run(self) -> None:
        try:
            from manipulation.simulation import Simulator, build_mujoco_model

            sim = Simulator(build_mujoco_model(self.scene))
        except Exception as e:  # MuJoCo's GL errors have no common class
            self.on_error(f"camera images are not rendered: MuJoCo could not start ({e}); set MUJOCO_GL=egl or osmesa.")
            return
        try:
            while not self._stop:
                self._wake.wait()
                q = self._next()
                if q is None or self._stop:
                    continue
                sim.reset(q)
                self.on_images({name: _downscaled(sim.render(name)) for name in self.scene.cameras})
        except Exception as e:
            self.on_error(f"camera images are no longer rendered: {e}")
        finally:
            sim.close()

    def close(self) -> None:
        self._stop = True
        self._wake.set()
        self._thread.join(timeout=5.0)

"""The recordings of one run, the video (``video``) and the MCAP (``mcap``), as the
executor's callbacks; each file is moved into place only when the run is over."""

from __future__ import annotations

from pathlib import Path

from manipulation.execution.executor import vision_active


class Recordings:
    """Open the files asked for (``None``: not recorded) before the run starts, so that a
    path that cannot be written is refused before any simulation; :meth:`options` are
    the callbacks for :class:`~manipulation.execution.ExecutionOptions`; :meth:`close`
    keeps them (with the report's summary in the MCAP) or removes them."""

    def __init__(self, scene, mj, video: Path | None = None, mcap: Path | None = None, vision: bool = True) -> None:
        self.video = self.mcap = None
        try:
            if video is not None:
                from manipulation.execution.video import VideoRecorder

                self.video = VideoRecorder(video, scene, mj.model)
            if mcap is not None:
                from manipulation.execution.mcap import RunRecorder

                # with vision off nothing renders the cameras: the recording does
                self.mcap = RunRecorder(mcap, scene, mj, render_cameras=not vision_active(scene, vision))
        except BaseException:
            self.close(keep=False)
            raise

    @property
    def _open(self) -> list:
        return [r for r in (self.video, self.mcap) if r is not None]

    def options(self) -> dict:
        """``on_step``, ``on_image`` and ``on_trace`` of the recordings (``None`` where none)."""
        recorders = self._open

        def step(sim, t: float) -> None:
            for r in recorders:
                r(sim, t)

        return {"on_step": step if recorders else None,
                "on_image": self.mcap.on_image if self.mcap is not None else None,
                "on_trace": self.mcap.on_trace if self.mcap is not None else None}

    def close(self, report=None, keep: bool = True) -> None:
        """Keep the files (the MCAP ends with ``report``'s summary), or remove them."""
        if keep and report is not None and self.mcap is not None:
            self.mcap.finish(report)
        for r in self._open:
            r.close(keep=keep)

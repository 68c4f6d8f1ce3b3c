"""The viewer's page: the drawn scene, and for a plan or a run a timeline (slider,
play/pause, speed), the current segment as text and the constraint graph with the
current state highlighted; for a run also the task errors plotted over simulated time.

A problem shows its init configuration, with the goal as a ghost."""

from __future__ import annotations

import threading
import time
from dataclasses import dataclass

import numpy as np

from manipulation.graph.export import GraphvizMissing
from manipulation.viewer.camera_images import IMAGE_WIDTH, CameraImages
from manipulation.viewer.drawing import GROUPS, SceneDrawing
from manipulation.viewer.graph_svg import graph_svg, highlighted
from manipulation.viewer.sources import ViewInput
from manipulation.viewer.timeline import PlanTimeline, RunTimeline

FPS = 30.0
LOG_FLOOR = 1e-4
SPEEDS = ("0.25", "0.5", "1", "2", "4")
NO_IMAGES = ("The report stores no camera images (each segment keeps whether vision saw the object, not "
             "the frames). Shown: the simulated run (solid), the plan as it was scheduled (blue ghost), the "
             "task errors, and under *camera images* the cameras re-rendered at the simulated configuration.")
RENDERED = ("Rendered by MuJoCo at the configuration shown ({which}), fingers open: neither plans nor "
            "reports store images.")


def timeline_of(view: ViewInput) -> PlanTimeline | RunTimeline | None:
    """The timeline of a plan or a run; None for a problem (or a plan of no segment)."""
    if view.plan is None or not view.plan.segments:
        return None
    plan = PlanTimeline.of(view.scene.model, view.plan)
    if view.report is None:
        return plan
    segs = view.report.model.segments or []
    reached = len(segs) if segs else 1
    planned = np.array([s.planned_start for s in segs] or [0.0])
    starts = np.array([s.start for s in segs] or [0.0])
    return RunTimeline(view.scene.model, PlanTimeline(plan.model, plan.segments[:reached], plan.starts[:reached]),
                       planned, starts, view.report.trajectory_t, view.report.trajectory_q,
                       max(view.report.model.simulated_s, float(starts[-1])))


@dataclass(frozen=True)
class SegmentText:
    """The lines the state panel shows for one segment."""

    index: int
    count: int
    transition: str
    from_state: str
    to_state: str
    containing: str

    def markdown(self, t: float, duration: float) -> str:
        return (f"**segment {self.index + 1} of {self.count}**, t = {t:.2f} of {duration:.2f} s  \n"
                f"transition: `{self.transition}`  \n"
                f"from `{self.from_state}` to `{self.to_state}`  \n"
                f"in state `{self.containing}`")


def segment_texts(view: ViewInput) -> tuple[SegmentText, ...]:
    segs = view.plan.segments if view.plan is not None else ()
    transitions = {t.name: t for t in view.graph.transitions}
    out = []
    for k, s in enumerate(segs):
        containing = transitions[s.transition].containing if s.transition in transitions else "(not in the graph)"
        out.append(SegmentText(k, len(segs), s.transition, s.from_state, s.to_state, containing))
    return tuple(out)


def _log_plottable(values: np.ndarray) -> np.ndarray:
    """Errors on a log scale: an exact zero drawn at :data:`LOG_FLOOR` (a log axis has no
    zero); nan (no such task then) stays a gap."""
    v = np.asarray(values, dtype=float)
    return np.where(np.isnan(v), np.nan, np.maximum(v, LOG_FLOOR))


def _graph_note(view: ViewInput) -> tuple[str | None, str]:
    """The SVG of the graph, or None and the reason it is not drawn."""
    try:
        return graph_svg(view.graph), ""
    except GraphvizMissing:
        return None, ("The constraint graph is not drawn: Graphviz's `dot` is not installed "
                      "(Debian/Ubuntu: `apt-get install graphviz`).")


class Viewer:
    """One viewer page on ``server`` for ``view``; :meth:`show` moves it to time t."""

    def __init__(self, server, view: ViewInput, camera_images: bool = True) -> None:
        self.server = server
        self.view = view
        self.timeline = timeline_of(view)
        ghost = view.kind == "problem" or (view.report is not None and view.report.has_trajectory)
        self.drawing = SceneDrawing(server, view.scene, ghost=ghost)
        self.texts = segment_texts(view)
        self.svg, graph_note = _graph_note(view)
        self._svg_cache: dict[int, str] = {}
        self.playing = False
        self._stop = threading.Event()
        gui = server.gui
        gui.configure_theme(control_width="large")
        gui.add_markdown(self._title())
        self.status = gui.add_markdown("")
        if self.timeline is not None:
            self._add_timeline(gui)
        if view.report is not None:
            self._add_report(gui)
        with gui.add_folder("constraint graph", expand_by_default=view.kind != "problem"):
            self.graph_panel = gui.add_html(self.svg and highlighted(self.svg, None, None) or "")
            if graph_note:
                gui.add_markdown(graph_note)
        self.cameras = self._add_cameras(gui) if camera_images and view.scene.cameras else None
        with gui.add_folder("show", expand_by_default=False):
            for group in GROUPS:
                box = gui.add_checkbox(group, True)
                box.on_update(lambda e, g=group: self.drawing.set_group_visible(g, e.target.value))
        self._frame_camera()
        self.show(0.0, first=True)

    # ------------------------------------------------------------ panels
    def _title(self) -> str:
        v = self.view
        lines = [f"**manip view** · {v.kind} `{v.path.name}`"]
        if v.plan is not None:
            lines.append(f"{len(v.plan.segments)} segments, planner {v.plan.planner}, seed {v.plan.seed}")
        if v.report is not None:
            r = v.report.model
            verdict = "success" if r.success else f"FAILED ({(r.failure or {}).get('reason', 'goal not reached')})"
            lines.append(f"run: {verdict}, {r.simulated_s:.1f} s simulated, vision {'on' if r.vision else 'off'}")
        if v.kind == "problem":
            lines.append("init configuration; the goal as a blue ghost")
        return "  \n".join(lines)

    def _add_timeline(self, gui) -> None:
        duration = max(self.timeline.duration, 1e-3)
        self.slider = gui.add_slider("time (s)", min=0.0, max=duration, step=min(0.01, duration / 100), initial_value=0.0)
        self.slider.on_update(lambda e: self.show(self.slider.value))
        self.play_button = gui.add_button("play")
        self.play_button.on_click(lambda e: self.toggle_play())
        self.speed = gui.add_dropdown("speed", SPEEDS, initial_value="1")
        threading.Thread(target=self._play_loop, name="manip-view-player", daemon=True).start()

    def _add_report(self, gui) -> None:
        report = self.view.report
        with gui.add_folder("run"):
            if not report.has_trajectory:
                gui.add_markdown("The report holds no simulated trajectory (written by an older `manip execute`): "
                                 "the plan is shown as the run scheduled it. Re-run `manip execute -o` to record one.")
            self.error_text = gui.add_markdown("")
            if report.errors is not None and len(report.errors.t) > 1:
                self._add_error_plot(gui, report.errors)
            gui.add_markdown(NO_IMAGES if self.view.scene.cameras else "The problem declares no camera.")

    def _add_cameras(self, gui) -> CameraImages:
        which = {"problem": "init", "plan": "planned", "report": "simulated"}[self.view.kind]
        with gui.add_folder("camera images", expand_by_default=False):
            note = gui.add_markdown(RENDERED.format(which=which))
            images = {}
            for name, c in self.view.scene.cameras.items():
                w, h = c.resolution
                blank = np.full((max(1, h * IMAGE_WIDTH // w), IMAGE_WIDTH, 3), 255, dtype=np.uint8)
                images[name] = gui.add_image(blank, label=name, format="jpeg")

        def show_images(rendered: dict[str, np.ndarray]) -> None:
            for name, image in rendered.items():
                images[name].image = image
            self.images_rendered += 1

        def say(message: str) -> None:
            note.content = message

        self.images_rendered = 0
        self.camera_handles = images
        return CameraImages(self.view.scene, show_images, say)

    def _add_error_plot(self, gui, e) -> None:
        import viser.uplot as up

        # in mm, deg and mrad: uPlot's log axis labels values below 0.01 as 0
        series = (up.Series(label="t (s)"),
                  up.Series(label="position (mm)", stroke="#d35400", width=1.5),
                  up.Series(label="orientation (deg)", stroke="#2471a3", width=1.5),
                  up.Series(label="posture (mrad)", stroke="#7d7d7d", width=1.0))
        data = (np.asarray(e.t, dtype=float), _log_plottable(1000.0 * e.transition_position),
                _log_plottable(np.degrees(e.transition_orientation)), _log_plottable(1000.0 * e.posture))
        gui.add_uplot(data, series, title="task errors", scales={"x": {"time": False}, "y": {"distr": 3}}, aspect=1.4)

    def _frame_camera(self) -> None:
        """Look at the scene's bodies from the front-right, above."""
        self.drawing.pose(self._frame(0.0)[0], first=True)
        pts = np.array([self.drawing.gdata.oMg[b.index].translation for b in self.drawing.meshes]) if self.drawing.meshes else np.zeros((1, 3))
        centre = np.median(pts, axis=0)
        radius = max(float(np.percentile(np.linalg.norm(pts - centre, axis=1), 90)), 0.3)
        self.server.initial_camera.look_at = tuple(centre)
        self.server.initial_camera.position = tuple(centre + 1.4 * radius * np.array([1.0, -1.0, 0.8]))
        self.server.initial_camera.up = (0.0, 0.0, 1.0)

    # ------------------------------------------------------------ time
    def _frame(self, t: float) -> tuple[np.ndarray, np.ndarray | None]:
        if self.timeline is not None:
            return self.timeline.frame_at(t)
        return self.view.scene.q_init, self.view.scene.q_goal

    def show(self, t: float, first: bool = False) -> None:
        """Draw the scene at time ``t`` and update the texts and the graph."""
        q, ghost = self._frame(t)
        self.drawing.pose(q, ghost, first=first)
        if self.cameras is not None:
            self.cameras.request(q)
        if self.timeline is None:
            self.status.content = "" if self.view.plan is None else "the plan has no segment: start and goal coincide"
            return
        k = self.timeline.segment_at(t)
        self.status.content = self.texts[k].markdown(t, self.timeline.duration)
        if self.svg is not None:
            if k not in self._svg_cache:
                self._svg_cache[k] = highlighted(self.svg, self.texts[k].from_state, self.texts[k].transition)
            self.graph_panel.content = self._svg_cache[k]
        if self.view.report is not None:
            self.error_text.content = self._errors_at(t)

    def _errors_at(self, t: float) -> str:
        e = self.view.report.errors
        if e is None or len(e.t) == 0:
            return "no task errors recorded"
        i = int(np.clip(np.searchsorted(e.t, t), 0, len(e.t) - 1))
        pos, rot = e.transition_position[i], e.transition_orientation[i]
        task = ("no transition task" if np.isnan(pos) else f"transition task {1000 * pos:.1f} mm, {np.degrees(rot):.2f} deg")
        return f"errors at {e.t[i]:.2f} s: {task}; posture {e.posture[i]:.4f} rad"

    def toggle_play(self) -> None:
        self.playing = not self.playing
        if self.playing and self.slider.value >= self.timeline.duration:
            self.slider.value = 0.0
        self.play_button.label = "pause" if self.playing else "play"

    def _play_loop(self) -> None:
        last = time.perf_counter()
        while not self._stop.wait(1.0 / FPS):
            now = time.perf_counter()
            if self.playing:
                t = min(self.slider.value + (now - last) * float(self.speed.value), self.timeline.duration)
                self.slider.value = t
                if t >= self.timeline.duration:
                    self.toggle_play()
            last = now

    def close(self) -> None:
        self._stop.set()
        if self.cameras is not None:
            self.cameras.close()

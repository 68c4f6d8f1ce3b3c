"""Time along a plan or a run: which segment is active at time t, and the configuration
there.

A plan's segments play one after the other: segment k spans
:math:`[T_k, T_k + \\tau_k]`, :math:`T_k = \\sum_{j<k} \\tau_j` with :math:`\\tau_k` its last
waypoint time. Between waypoints the path is the plan file's geodesic,
:math:`q(t) = \\mathrm{interpolate}(q_i, q_{i+1}, (t - t_i)/(t_{i+1} - t_i))`.

A run (an execution report) is on simulated time: the simulated configuration is
interpolated the same way between the report's samples, and the planned configuration
at simulated time t is segment k's at :math:`t - p_k`, :math:`p_k` the time its planned
motion began in the run (``planned_start``), held at its ends."""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
import pinocchio as pin

from manipulation.planning.plan_file import Plan, Segment


def _along(model: pin.Model, times: np.ndarray, waypoints: np.ndarray, t: float) -> np.ndarray:
    """The geodesic interpolation of ``waypoints`` (reached at ``times``) at ``t``, held
    at the first and last waypoint outside their times."""
    if t <= times[0] or len(times) == 1:
        return waypoints[0].copy()
    if t >= times[-1]:
        return waypoints[-1].copy()
    i = int(np.searchsorted(times, t, side="right")) - 1
    span = times[i + 1] - times[i]
    s = 0.0 if span <= 0 else (t - times[i]) / span
    return pin.interpolate(model, waypoints[i], waypoints[i + 1], s)


@dataclass(frozen=True)
class PlanTimeline:
    """The plan's segments laid end to end (see the module docstring)."""

    model: pin.Model
    segments: tuple[Segment, ...]
    starts: np.ndarray  # (n,) T_k

    @classmethod
    def of(cls, model: pin.Model, plan: Plan) -> "PlanTimeline":
        durations = np.array([float(s.times[-1]) for s in plan.segments])
        return cls(model, plan.segments, np.concatenate([[0.0], np.cumsum(durations)[:-1]]))

    @property
    def duration(self) -> float:
        return float(self.starts[-1] + self.segments[-1].times[-1])

    def segment_at(self, t: float) -> int:
        """The index of the segment playing at ``t`` (the later one at a boundary)."""
        return int(np.clip(np.searchsorted(self.starts, t, side="right") - 1, 0, len(self.segments) - 1))

    def configuration_at(self, t: float) -> np.ndarray:
        k = self.segment_at(t)
        seg = self.segments[k]
        return _along(self.model, seg.times, seg.waypoints, t - self.starts[k])

    def frame_at(self, t: float) -> tuple[np.ndarray, np.ndarray | None]:
        """What to draw at ``t``: the configuration, and no ghost."""
        return self.configuration_at(t), None


@dataclass(frozen=True)
class RunTimeline:
    """A run on simulated time: the sampled simulated configurations and, beside them,
    the plan as the run scheduled it (see the module docstring)."""

    model: pin.Model
    plan: PlanTimeline
    planned_starts: np.ndarray  # (n,) p_k, one per segment the run reached
    segment_starts: np.ndarray  # (n,) when each segment's stack took over
    sample_t: np.ndarray  # (k,)
    sample_q: np.ndarray  # (k, nq); empty: the run's trajectory is unknown
    end: float

    @property
    def duration(self) -> float:
        return self.end

    def segment_at(self, t: float) -> int:
        return int(np.clip(np.searchsorted(self.segment_starts, t, side="right") - 1, 0, len(self.segment_starts) - 1))

    def planned_at(self, t: float) -> np.ndarray:
        k = self.segment_at(t)
        seg = self.plan.segments[k]
        return _along(self.model, seg.times, seg.waypoints, t - self.planned_starts[k])

    def simulated_at(self, t: float) -> np.ndarray | None:
        if len(self.sample_t) == 0:
            return None
        return _along(self.model, self.sample_t, self.sample_q, t)

    def frame_at(self, t: float) -> tuple[np.ndarray, np.ndarray | None]:
        """What to draw at ``t``: the simulated configuration with the planned one as
        its ghost; the planned one alone when the run's trajectory is unknown."""
        planned = self.planned_at(t)
        simulated = self.simulated_at(t)
        return (planned, None) if simulated is None else (simulated, planned)

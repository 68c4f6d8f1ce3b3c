"""A filter of one marker's world pose over camera frames: outlier rejection, smoothing,
and the policy applied when the marker is not seen.

Each accepted measurement ``M`` moves the estimate ``E`` part of the way on SE(3):

    E <- E exp(alpha log(E^-1 M)),    0 < alpha <= 1 (1: no smoothing).

A measurement farther than ``max_jump_translation`` / ``max_jump_rotation`` from the
estimate is an outlier and counts as a frame without the marker, unless
``confirm_frames`` consecutive outliers agree with each other: then the marker really
moved (while occluded, say) and the estimate restarts from them.

When the marker is not seen (``execution.marker_lost``):

* ``hold``: the last estimate is kept for ``hold_time`` seconds, then :class:`MarkerLost`;
  frames in which the caller knows why the marker cannot be seen (``explained``: the
  robot's own body is on the line of sight) do not count: the estimate is held as long
  as the robot hides the marker, and ``hold_time`` runs only while nothing does;
* ``model``: the model's pose (what the plan believes) is used until the marker is seen;
* ``stop``: :class:`MarkerLost` at once.

Before the first sighting there is nothing to hold or to lose: the model's pose is used
whatever the policy (a wrist camera sees the marker only once it approaches).
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import Literal

import numpy as np
import pinocchio as pin

from manipulation.errors import ExecutionFailed
from manipulation.spec.models import ExecutionSettings

Policy = Literal["hold", "model", "stop"]
Source = Literal["vision", "hold", "model"]


class MarkerLost(ExecutionFailed):
    """A tracked marker left the camera's view and the policy says to stop."""


@dataclass(frozen=True)
class FilterSettings:
    marker_lost: Policy = "hold"
    hold_time: float = 0.5  # s
    smoothing: float = 0.5  # alpha, the weight of a new measurement
    max_jump_translation: float = 0.02  # m
    max_jump_rotation: float = 0.26  # rad (15 deg)
    confirm_frames: int = 3

    @classmethod
    def from_execution(cls, execution: ExecutionSettings, **overrides) -> "FilterSettings":
        """The settings a problem's ``execution`` section gives (``vision``, ``marker_lost``, ``hold_time``)."""
        return cls(marker_lost=execution.marker_lost, hold_time=execution.hold_time, **overrides)


@dataclass(frozen=True)
class Estimate:
    """The filtered pose at one instant, and where it comes from."""

    pose: pin.SE3
    source: Source
    last_seen: float | None  # time of the last accepted measurement; None before the first


def _distance(A: pin.SE3, B: pin.SE3) -> tuple[float, float]:
    """Translation (m) and rotation (rad) between two poses."""
    delta = A.inverse() * B
    return float(np.linalg.norm(delta.translation)), float(np.linalg.norm(pin.log3(delta.rotation)))


class PoseFilter:
    """The filter of one marker (``name`` is used in messages)."""

    def __init__(self, name: str, settings: FilterSettings = FilterSettings()) -> None:
        self.name = name
        self.settings = settings
        self.reset()

    def reset(self) -> None:
        self._estimate: pin.SE3 | None = None
        self._last_seen: float | None = None
        self._accounted: float | None = None  # last time the marker was seen, or known to be hidden
        self._candidates: list[pin.SE3] = []

    def update(self, t: float, measured: pin.SE3 | None, model: pin.SE3, explained: bool = False) -> Estimate:
        """The estimate at time ``t`` given this frame's measurement (None: not seen) and
        the model's pose of the same marker; ``explained``: not seen for a known reason
        (module docstring). Raises :class:`MarkerLost` as the policy says."""
        if measured is not None and self._accept(measured):
            self._last_seen = self._accounted = t
            return Estimate(self._estimate.copy(), "vision", t)
        if explained and measured is None and self._estimate is not None and self.settings.marker_lost == "hold":
            self._accounted = t
        return self._lost(t, model)

    def _accept(self, measured: pin.SE3) -> bool:
        s = self.settings
        if self._estimate is None:
            self._estimate = measured.copy()
            return True
        if self._close(self._estimate, measured):
            self._candidates.clear()
            self._estimate = self._estimate * pin.exp6(s.smoothing * pin.log6(self._estimate.inverse() * measured))
            return True
        if self._candidates and not self._close(self._candidates[-1], measured):
            self._candidates.clear()
        self._candidates.append(measured.copy())
        if len(self._candidates) >= s.confirm_frames:
            self._estimate = self._candidates[-1]
            self._candidates.clear()
            return True
        return False

    def _close(self, A: pin.SE3, B: pin.SE3) -> bool:
        translation, rotation = _distance(A, B)
        return translation <= self.settings.max_jump_translation and rotation <= self.settings.max_jump_rotation

    def _lost(self, t: float, model: pin.SE3) -> Estimate:
        s = self.settings
        if self._estimate is None or s.marker_lost == "model":
            return Estimate(model.copy(), "model", self._last_seen)
        unseen = t - self._last_seen
        if s.marker_lost == "hold" and t - self._accounted <= s.hold_time:
            return Estimate(self._estimate.copy(), "hold", self._last_seen)
        raise MarkerLost(
            f"marker '{self.name}' has not been seen for {unseen:.2f} s (last seen at t = {self._last_seen:.2f} s"
            + (f", hidden by the robot until t = {self._accounted:.2f} s" if self._accounted > self._last_seen else "")
            + ") and "
            f"execution.marker_lost is '{s.marker_lost}'"
            + (f" with hold_time {s.hold_time:g} s" if s.marker_lost == "hold" else "")
            + ". Keep the marker in the camera's view (an occluding gripper or a path leaving the field of view), "
            "raise execution.hold_time, or set execution.marker_lost: model to go on with the model's pose."
        )

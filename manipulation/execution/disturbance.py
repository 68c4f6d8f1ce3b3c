"""Changes of the world during a run, for tests and benchmarks, applied in the simulator
as a real world would impose them; the executor is told nothing of them.

* ``push``: the object is moved on its support by (dx, dy) in the world and turned by
  dyaw about the vertical through its origin (as a hand pushing it would leave it);
* ``drop``: the gripper holding the object lets go (its fingers open, its weld is
  turned off), as a slipping or failing grasp would;
* ``occlude``: the object's markers are not drawn in any camera image for a while, as
  if something stood between them and the cameras.

A disturbance happens at a simulated time (``@t=3.0``, ``@t=2..6`` for an occlusion) or
at the start of the k-th segment run (``@segment=5``; an occlusion then lasts that
segment). Segments are counted in the order they are run, those of a replanned
sequence after the ones already run.
"""

from __future__ import annotations

import math
import re
from dataclasses import dataclass
from typing import Literal

import numpy as np

from manipulation.errors import ManipError
from manipulation.execution.perturbation import Perturbation, parse_angle

Kind = Literal["push", "drop", "occlude"]
KINDS = ("push", "drop", "occlude")
USAGE = ("write OBJECT:push:dx,dy,dyaw@t=T, OBJECT:drop@t=T or OBJECT:occlude@t=T1..T2, with @segment=K in place of "
         "@t=... to act at the start of the K-th segment run (e.g. 'box:push:0.08,0.05,30deg@t=3.0', "
         "'box:drop@segment=5', 'box:occlude@t=2..6')")


class BadDisturbance(ManipError):
    """A ``--disturb`` or ``--disturb-range`` value that cannot be read."""

    exit_code = 2


@dataclass(frozen=True)
class Disturbance:
    obj: str
    kind: Kind
    at: float | None = None  # s, simulated time it starts (None: at the start of ``segment``)
    until: float | None = None  # s, end of an occlusion given in time
    segment: int | None = None  # index of the segment run at whose start it happens
    push: Perturbation | None = None  # the displacement of a push

    def starts(self, t: float, segment: int) -> bool:
        """Whether it begins at time ``t`` in segment ``segment`` (checked once a step)."""
        return (self.at is not None and t + 1e-9 >= self.at) or (self.segment is not None and segment >= self.segment)

    def ends(self, t: float, segment: int) -> bool:
        """Whether an occlusion that has begun is over."""
        if self.until is not None:
            return t + 1e-9 >= self.until
        return self.segment is not None and segment > self.segment

    def text(self) -> str:
        """The ``--disturb`` argument that reproduces it."""
        what = self.kind
        if self.push is not None:
            p = self.push
            what += f":{p.dx:.4f},{p.dy:.4f},{math.degrees(p.dyaw):.2f}deg"
        if self.segment is not None:
            when = f"segment={self.segment}"
        else:
            when = f"t={self.at:.3f}" + (f"..{self.until:.3f}" if self.until is not None else "")
        return f"{self.obj}:{what}@{when}"

    def to_dict(self) -> dict:
        d = {"object": self.obj, "kind": self.kind, "t": self.at, "until": self.until, "segment": self.segment}
        if self.push is not None:
            d.update(dx=self.push.dx, dy=self.push.dy, dyaw=self.push.dyaw)
        return d


_TRIGGER = re.compile(r"^(t|segment)=([^.]+(?:\.\d+)?)(?:\.\.(.+))?$")


def parse_disturbance(text: str, objects) -> Disturbance:
    """``OBJECT:KIND[:dx,dy,dyaw]@TRIGGER`` (module docstring)."""
    head, at, trigger = text.partition("@")
    parts = head.split(":")
    if not at or len(parts) not in (2, 3) or parts[1] not in KINDS:
        raise BadDisturbance(f"--disturb '{text}' cannot be read: {USAGE}.")
    name, kind = parts[0], parts[1]
    if name not in objects:
        raise BadDisturbance(f"--disturb '{text}': the problem has no object '{name}' (objects: {', '.join(objects) or 'none'}).")
    if (kind == "push") != (len(parts) == 3):
        raise BadDisturbance(f"--disturb '{text}': a push takes dx,dy,dyaw and a {kind} takes none: {USAGE}.")
    m = _TRIGGER.match(trigger.strip())
    try:
        if m is None:
            raise ValueError
        push = None
        if kind == "push":
            values = parts[2].split(",")
            if len(values) != 3:
                raise ValueError
            push = Perturbation(name, float(values[0]), float(values[1]), parse_angle(values[2]))
        start, end = m.group(2), m.group(3)
        if (end is not None) != (kind == "occlude" and m.group(1) == "t"):
            raise ValueError  # only an occlusion in time has an end; one at a segment lasts it
        if m.group(1) == "segment":
            k = int(start)
            if k < 0:
                raise ValueError
            return Disturbance(name, kind, segment=k, push=push)
        t0, t1 = float(start), None if end is None else float(end)
        if t0 < 0 or (t1 is not None and t1 <= t0):
            raise ValueError
        return Disturbance(name, kind, at=t0, until=t1, push=push)
    except ValueError:
        raise BadDisturbance(f"--disturb '{text}' cannot be read: {USAGE}.") from None


# ----------------------------------------------------------------------------- random draws
@dataclass(frozen=True)
class DisturbanceRange:
    """What ``--disturb-range`` draws from: a kind, its size (a push's largest shift and
    turn, an occlusion's duration) and the kind of segment it happens in (the first one
    of the plan)."""

    kind: Kind
    during: str  # a segment kind: approach, grasp, lift, transfer, put, release, transit
    shift: float = 0.0  # m
    turn: float = 0.0  # rad
    duration: float = 0.0  # s

    def text(self) -> str:
        size = {"push": f":{self.shift:g},{math.degrees(self.turn):g}deg", "occlude": f":{self.duration:g}"}.get(self.kind, "")
        return f"{self.kind}{size}@{self.during}"


RANGE_USAGE = ("write push:SHIFT,TURN@KIND, drop@KIND or occlude:SECONDS@KIND, KIND the kind of segment it happens in "
               "(approach, grasp, lift, transfer, put, release, transit), e.g. 'push:0.10,30deg@approach', "
               "'drop@transfer', 'occlude:2@approach'")
SEGMENT_KINDS = ("transit", "approach", "grasp", "lift", "transfer", "put", "release", "handover")


def parse_disturbance_range(text: str) -> DisturbanceRange:
    head, at, during = text.partition("@")
    kind, _, size = head.partition(":")
    try:
        if not at or kind not in KINDS or during not in SEGMENT_KINDS:
            raise ValueError
        if kind == "push":
            shift, turn = size.split(",")
            r = DisturbanceRange("push", during, shift=float(shift), turn=parse_angle(turn))
        elif kind == "occlude":
            r = DisturbanceRange("occlude", during, duration=float(size))
        elif size:
            raise ValueError
        else:
            r = DisturbanceRange("drop", during)
        if min(r.shift, r.turn, r.duration) < 0 or (kind == "occlude" and r.duration <= 0):
            raise ValueError
        return r
    except ValueError:
        raise BadDisturbance(f"--disturb-range '{text}' cannot be read: {RANGE_USAGE}.") from None


def segment_windows(scene, roles, plan) -> list[tuple[str, float, float]]:
    """(kind, planned start, planned end) of every segment on the plan's own timeline,
    with a finger gripper's settling (``execution.settle_time``) before the motion that
    follows its closing or opening."""
    finger_grippers = {g for g, frame in scene.grippers.items() if frame.hold != "weld"}
    settle_time = scene.problem.execution.settle_time
    out, t = [], 0.0
    previous = None
    for role, seg in zip(roles, plan.segments):
        acting = role.gripper if role.action == "release" else (previous.gripper if previous is not None
                                                                 and previous.action == "grasp" else None)
        if acting in finger_grippers:
            t += settle_time
        out.append((role.kind, t, t + float(seg.times[-1])))
        t += float(seg.times[-1])
        previous = role
    return out


def random_disturbance(obj: str, r: DisturbanceRange, windows, rng: np.random.Generator) -> Disturbance:
    """A disturbance of ``obj`` at a time uniform in the first planned segment of kind
    ``r.during`` (its middle 80 %: a push at the very end of an approach is a push of
    the hand's contents); a push of length uniform in [0, shift] in a uniform
    direction with a turn uniform in [-turn, turn]."""
    window = next(((a, b) for kind, a, b in windows if kind == r.during and b > a), None)
    if window is None:
        raise BadDisturbance(f"--disturb-range '{r.text()}': the plan has no {r.during} segment to disturb; "
                             f"its segments are {', '.join(dict.fromkeys(k for k, _, _ in windows))}.")
    a, b = window
    t = a + (b - a) * rng.uniform(0.1, 0.9)
    if r.kind == "push":
        d, angle = r.shift * rng.uniform(), rng.uniform(0.0, 2 * math.pi)
        push = Perturbation(obj, d * math.cos(angle), d * math.sin(angle), rng.uniform(-r.turn, r.turn))
        return Disturbance(obj, "push", at=round(t, 3), push=push)
    if r.kind == "occlude":
        return Disturbance(obj, "occlude", at=round(t, 3), until=round(t + r.duration, 3))
    return Disturbance(obj, "drop", at=round(t, 3))


# ----------------------------------------------------------------------------- in the simulator
@dataclass
class DisturbanceSchedule:
    """The disturbances of a run, applied to the simulator ``sim`` as their time comes
    (``step`` once a control step); ``applied`` logs (time, text) of what happened."""

    disturbances: tuple[Disturbance, ...]
    sim: object
    scene: object

    def __post_init__(self) -> None:
        self._started: set[int] = set()
        self._ended: set[int] = set()
        self.applied: list[tuple[float, str]] = []

    def step(self, t: float, segment: int) -> None:
        for k, d in enumerate(self.disturbances):
            if k not in self._started and d.starts(t, segment):
                self._started.add(k)
                self._begin(d)
                self.applied.append((t, d.text()))
            elif d.kind == "occlude" and k in self._started and k not in self._ended and d.ends(t, segment):
                self._ended.add(k)
                self._show(d.obj, True)
                self.applied.append((t, f"{d.obj}: markers visible again"))

    def _begin(self, d: Disturbance) -> None:
        if d.kind == "push":
            self.sim.set_object_pose(d.obj, d.push.apply(self.sim.object_pose(d.obj)))
        elif d.kind == "drop":
            for g in self.sim.grippers_holding(d.obj):
                self.sim.release(g)
        else:
            self._show(d.obj, False)

    def _show(self, obj: str, visible: bool) -> None:
        for name, mk in self.scene.markers.items():
            if mk.owner == obj:
                self.sim.set_marker_visible(name, visible)

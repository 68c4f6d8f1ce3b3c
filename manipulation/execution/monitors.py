"""What tells the executor that the world is no longer the one its segment was planned
for. Each segment gets a :class:`SegmentMonitor`, fed every control step with what the
robot measures (never the simulator's ground truth):

* **off plan**: a tracked object (one the segment's transition task needs, not held)
  is seen farther than :data:`TUBE` from where the plan put it. The transition task
  takes in the error found at the segment's start and fades it out, so a servo absorbs
  a model error; past the tube the planned arm motion itself no longer suits (panda_box
  fails at 20 cm / 90 deg on joint limits and a blocked grasp, succeeds 10/10 at
  10 cm / 45 deg): 5 cm and 30 deg keep half that margin.
* **moved**: a tracked object's estimate jumps by more than :data:`JUMP` between two
  frames. Nothing in the plan moves an object nobody holds; the vision filter takes
  such a jump only once ``confirm_frames`` frames agree on it, so it is a real motion,
  not an outlier. 2 cm and 15 deg are the filter's outlier gate.
* **grasp lost**: a finger gripper's fingers move more than :data:`FINGER_SLIP` from where
  they settled on the object (they close on air, or were opened), or a weld gripper's
  weld (its vacuum or magnet) reads off. A 1 mm squeeze is what holds panda_box's cube;
  5 mm is five times that and far below an open hand's travel.
* **moved elsewhere**: an object the segment does not use (not tracked, not held)
  whose marker a camera sees is seen farther than :data:`TUBE` from where the plan
  puts it: something moved it (a push, another robot), and a later segment, or this
  one's motion, would meet it where it was not planned.
* **misplaced**: an object just released at its last placement of the plan is seen, by
  a camera fine enough at that distance (a pixel at the marker at most
  :data:`PLACE_PIXEL`), farther than :data:`PLACED` from where the plan puts it. The
  put drives the object where the hand believes it is, through the grasp measured when
  the fingers closed; a grasp that creeps while carried (panda_box: 5 mm along the
  fingers during a transfer that tilts the cube 37 deg) is seen by no sensor until the
  hand lets go. Half the goal's tolerance, so that what the check lets pass is within it
  with the view's error to spare; a camera whose pixel is a fifth of that measures it.
* **marker lost**: the filter raised :class:`~manipulation.vision.MarkerLost` (hidden
  longer than ``execution.hold_time``): the monitor turns it into an alarm.

A segment still not complete ``max_extra_time`` after its planned end (something blocks
it) is an alarm too (``timeout``), raised by the executor, and so is a weld gripper that
closes with no handle within its reach (``grasp_missed``: a vacuum or a magnet senses
that it holds nothing).
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field

import numpy as np
import pinocchio as pin

from manipulation.execution.report import ANGLE_TOLERANCE, POSITION_TOLERANCE, pose_error

TUBE = (0.05, math.radians(30.0))  # m, rad: a tracked object this far from its planned pose is off plan
JUMP = (0.02, math.radians(15.0))  # m, rad: an estimate that jumps this much between frames moved
FINGER_SLIP = 0.005  # m (or rad) a finger joint may move from where it settled on the object
PLACED = (POSITION_TOLERANCE / 2, ANGLE_TOLERANCE / 2)  # m, rad: a released object this far from its last planned placement is misplaced
PLACE_PIXEL = PLACED[0] / 5  # m: the largest pixel at the marker of a view that judges a placement


@dataclass(frozen=True)
class Alarm:
    """Why a segment stopped: ``cause`` one of off_plan, moved, grasp_lost, marker_lost,
    misplaced, timeout (the executor's: a segment late by ``max_extra_time``), grasp_missed
    (the executor's: a weld that did not take)."""

    cause: str
    obj: str | None
    gripper: str | None
    message: str


def outside(d: tuple[float, float], bound: tuple[float, float]) -> bool:
    """Whether a (distance, angle) pair is past ``bound`` in either."""
    return d[0] > bound[0] or d[1] > bound[1]


def _describe(d: tuple[float, float]) -> str:
    return f"{1000 * d[0]:.0f} mm and {math.degrees(d[1]):.0f} deg"


@dataclass
class SegmentMonitor:
    """The monitor of one segment; ``planned``: where the plan puts each tracked object
    during the segment."""

    planned: dict[str, pin.SE3]
    others: dict[str, pin.SE3] = field(default_factory=dict)  # the objects watched, not tracked, as planned
    servoed: frozenset[str] = frozenset()  # objects whose distance from the plan the servo is left to absorb (no tube)
    _last: dict[str, pin.SE3] = field(default_factory=dict)

    def check_others(self, glimpses: dict[str, pin.SE3]) -> Alarm | None:
        """Moved elsewhere (module docstring), from where the cameras last saw the
        objects watched."""
        for obj, planned in self.others.items():
            if obj in glimpses and outside(d := pose_error(planned, glimpses[obj]), TUBE):
                return Alarm("off_plan", obj, None, f"object '{obj}', which this segment does not use, is seen "
                             f"{_describe(d)} from where the plan puts it (more than {_describe(TUBE)}): something moved it")
        return None

    def check_vision(self, estimates: dict[str, pin.SE3], sources: dict[str, str]) -> Alarm | None:
        """Off plan or moved, from this step's filtered estimates of the tracked objects."""
        for obj, planned in self.planned.items():
            if sources.get(obj) != "vision" or obj not in estimates:
                continue
            seen = estimates[obj]
            last = self._last.get(obj)
            self._last[obj] = seen
            if last is not None and outside(pose_error(last, seen), JUMP):
                return Alarm("moved", obj, None, f"object '{obj}' moved by {_describe(pose_error(last, seen))} between two "
                             f"frames while nothing held it (more than {_describe(JUMP)})")
            d = pose_error(planned, seen)
            if obj not in self.servoed and outside(d, TUBE):
                return Alarm("off_plan", obj, None, f"object '{obj}' is seen {_describe(d)} from where the plan puts it "
                             f"(the segment absorbs {_describe(TUBE)})")
        return None

    @staticmethod
    def check_placed(obj: str, planned: pin.SE3, glimpses: dict[str, pin.SE3], pixels: dict[str, float]) -> Alarm | None:
        """Misplaced (module docstring): ``obj``, released at its last placement of the plan
        (``planned``), as the cameras last saw it; nothing when no view fine enough saw it."""
        if obj not in glimpses or pixels.get(obj, np.inf) > PLACE_PIXEL:
            return None
        d = pose_error(planned, glimpses[obj])
        if not outside(d, PLACED):
            return None
        return Alarm("misplaced", obj, None, f"object '{obj}', released at its last placement, is seen "
                     f"{1000 * d[0]:.1f} mm and {math.degrees(d[1]):.1f} deg from it (more than {1000 * PLACED[0]:.1f} mm "
                     f"or {math.degrees(PLACED[1]):.1f} deg): the grasp moved while it was carried")

    @staticmethod
    def check_grasps(sim, held: dict[str, tuple[str, str, np.ndarray | None]]) -> Alarm | None:
        """Grasp lost, from the finger joints and the weld switches. ``held``: gripper ->
        (handle, object, finger positions once settled on it: None before, and for a weld)."""
        for g, (h, obj, settled) in held.items():
            if g not in sim.mj.fingers:
                if not sim.weld_active(g, h):
                    return Alarm("grasp_lost", obj, g, f"the weld of '{g}' on '{h}' reads off: '{obj}' is no longer held")
                continue
            if settled is None:
                continue
            slip = float(np.max(np.abs(sim.finger_positions(g) - settled)))
            if slip > FINGER_SLIP:
                return Alarm("grasp_lost", obj, g, f"the fingers of '{g}' moved {1000 * slip:.0f} mm from where they "
                             f"closed on '{obj}' (more than {1000 * FINGER_SLIP:.0f} mm): it is no longer held")
        return None

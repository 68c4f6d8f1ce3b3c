"""Model errors on purpose: the real object is moved away from where the plan believes
it is, on its support (a shift dx, dy in the world and a turn dyaw about the world's
vertical through the object's origin)."""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np
import pinocchio as pin

from manipulation.errors import ManipError


class BadPerturbation(ManipError):
    """A ``--perturb`` or ``--perturb-range`` value that cannot be read."""

    exit_code = 2


@dataclass(frozen=True)
class Perturbation:
    obj: str
    dx: float  # m
    dy: float  # m
    dyaw: float  # rad

    def apply(self, pose: pin.SE3) -> pin.SE3:
        """``pose`` shifted and turned: :math:`R' = R_z(\\delta)R`, :math:`p' = p + (dx, dy, 0)`."""
        Rz = pin.utils.rpyToMatrix(0.0, 0.0, self.dyaw)
        return pin.SE3(Rz @ pose.rotation, pose.translation + np.array([self.dx, self.dy, 0.0]))

    def text(self) -> str:
        """The ``--perturb`` argument that reproduces it."""
        return f"{self.obj}:{self.dx:.4f},{self.dy:.4f},{math.degrees(self.dyaw):.2f}deg"

    def to_dict(self) -> dict:
        return {"object": self.obj, "dx": self.dx, "dy": self.dy, "dyaw": self.dyaw}


def parse_angle(text: str) -> float:
    """Radians from ``'0.26'`` or ``'15deg'``."""
    text = text.strip()
    if text.endswith("deg"):
        return math.radians(float(text[:-3]))
    return float(text)


def parse_perturbation(text: str, objects) -> Perturbation:
    """``OBJECT:dx,dy,dyaw`` (metres, metres, radians or ``15deg``)."""
    usage = "write OBJECT:dx,dy,dyaw with dx, dy in metres and dyaw in radians or degrees (e.g. 'box:0.02,-0.01,10deg')"
    name, sep, values = text.partition(":")
    parts = values.split(",")
    if not sep or len(parts) != 3:
        raise BadPerturbation(f"--perturb '{text}' cannot be read: {usage}.")
    if name not in objects:
        raise BadPerturbation(f"--perturb '{text}': the problem has no object '{name}' (objects: {', '.join(objects) or 'none'}).")
    try:
        return Perturbation(name, float(parts[0]), float(parts[1]), parse_angle(parts[2]))
    except ValueError:
        raise BadPerturbation(f"--perturb '{text}' cannot be read: {usage}.") from None


def parse_range(text: str) -> tuple[float, float]:
    """``'0.03,15deg'``: the largest shift (m) and turn (rad) of a random perturbation."""
    parts = text.split(",")
    try:
        shift, turn = float(parts[0]), parse_angle(parts[1])
        if len(parts) != 2 or shift < 0 or turn < 0:
            raise ValueError
    except (ValueError, IndexError):
        raise BadPerturbation(f"--perturb-range '{text}' cannot be read: write SHIFT,TURN with the shift in metres "
                              "and the turn in radians or degrees, both non-negative (e.g. '0.03,15deg').") from None
    return shift, turn


def random_perturbation(obj: str, shift: float, turn: float, rng: np.random.Generator) -> Perturbation:
    """A shift of length uniform in [0, ``shift``] in a uniform direction, and a turn
    uniform in [-``turn``, ``turn``]."""
    r, a = shift * rng.uniform(), rng.uniform(0.0, 2 * math.pi)
    return Perturbation(obj, r * math.cos(a), r * math.sin(a), rng.uniform(-turn, turn))

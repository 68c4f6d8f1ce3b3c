r"""Projection of a straight path on a leaf, step by step (HPP's ProgressiveProjector).

The straight path :math:`q(t) = \mathrm{interpolate}(q_0, q_1, t)` is cut into targets
:math:`q(t_k)` no farther apart than ``step`` (configuration-space distance); each target
is projected starting from the previous projected sample moved by the straight path's
own increment, :math:`p_{k-1} \oplus (q(t_k) \ominus q(t_{k-1}))`. The projection stops
at the first sample that fails, or that jumps: farther than ``jump_factor * step`` from
the previous sample, or no closer to the projected end than the previous sample was.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
import pinocchio as pin

from .constraint_set import ConstraintSet


@dataclass(frozen=True)
class ProjectedPath:
    """The valid prefix of a projected straight path.

    ``waypoints`` (k x nq) start at ``q0``; consecutive ones are within the
    jump bound, so their geodesic interpolation stays close to the leaf. ``fraction`` is
    the parameter t of the straight path reached (1.0 when the whole path projected).
    """

    waypoints: np.ndarray
    fraction: float
    success: bool
    reason: str
    """``"complete"``, ``"start not on the leaf"``, ``"projection failed"`` or ``"jump"``."""

    @property
    def end(self) -> np.ndarray:
        return self.waypoints[-1]


@dataclass(frozen=True)
class ProgressiveProjector:
    """Projects straight paths on the leaf ``constraints`` holds (its rhs set, e.g. by
    ``with_rhs_from(q_start)``; a set with ``rhs_from_input`` would re-take them at every
    sample and the path would not stay in one leaf)."""

    constraints: ConstraintSet
    step: float = 0.05
    """Largest distance between consecutive targets (``pin.distance``)."""
    jump_factor: float = 2.0

    def project(self, q0: np.ndarray, q1: np.ndarray) -> ProjectedPath:
        model = self.constraints.model
        cs = self.constraints
        q0 = np.asarray(q0, dtype=float)
        q1 = np.asarray(q1, dtype=float)
        if not cs.is_satisfied(q0):
            return ProjectedPath(np.array([q0]), 0.0, False, "start not on the leaf")
        length = float(pin.distance(model, q0, q1))
        n = max(1, int(np.ceil(length / self.step)))
        samples = [q0]
        previous_target = q0
        end = cs.project(q1, wrap_angles=False)
        goal = end.q if end.success else q1
        previous_to_goal = float(pin.distance(model, q0, goal))
        for k in range(1, n + 1):
            t = k / n
            target = pin.interpolate(model, q0, q1, t)
            guess = pin.integrate(
                model, samples[-1], pin.difference(model, previous_target, target)
            )
            res = cs.project(guess, wrap_angles=False)
            if not res.success:
                return self._prefix(samples, (k - 1) / n, "projection failed")
            jump = float(pin.distance(model, samples[-1], res.q))
            to_goal = float(pin.distance(model, res.q, goal))
            step_k = float(pin.distance(model, previous_target, target))
            if jump > self.jump_factor * max(step_k, 1e-12) + 1e-9 or (
                to_goal > previous_to_goal + 1e-9
            ):
                return self._prefix(samples, (k - 1) / n, "jump")
            samples.append(res.q)
            previous_target, previous_to_goal = target, to_goal
        return self._prefix(samples, 1.0, "complete")

    @staticmethod
    def _prefix(samples: list[np.ndarray], fraction: float, reason: str) -> ProjectedPath:
        return ProjectedPath(np.array(samples), float(fraction), reason == "complete", reason)

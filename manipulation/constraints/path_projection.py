r"""Projection of a straight path on a leaf, step by step (HPP's ProgressiveProjector).

The straight path :math:`q(t) = \mathrm{interpolate}(q_0, q_1, t)` is cut into targets
:math:`q(t_k)` no farther apart than ``step`` (configuration-space distance); each target
is projected starting from the previous projected sample moved towards it along the
leaf's tangent space, :math:`p_{k-1} \oplus (I - J^+J)(q(t_k) \ominus p_{k-1})`. The projection stops
at the first sample that fails, that jumps (farther than ``jump_factor`` times the step
from the previous sample) or that makes no progress (over ``progress_window`` samples, not closer to the
projected end by ``min_progress`` times the targets' motion: the leaf does not lead there,
e.g. two inverse-kinematics branches of a rigid leaf). A path is complete when its last sample is the projected end
(within ``end_tolerance``); the last sample is the projected end itself, when it is
within the jump bound of the sample before.

A caller that keeps only a valid prefix of the samples (a planner's extension, a
shortcut that needs all of them) passes ``accept``, a necessary condition on a sample
(collision-free): the projection stops before the first sample that fails it, since no
chord into it can be valid, and the samples beyond are not projected. The end itself is
projected when the progress test first needs it (``progress_window`` samples on) or at the
last target, so that a move stopped before costs no projection of an end it never reaches
(most of a planner's extensions stop at their first samples).
"""

from __future__ import annotations

import math
from collections.abc import Callable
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
    """``"complete"``, ``"start not on the leaf"``, ``"projection failed"``, ``"jump"``,
    ``"no progress"``, ``"end not reached"`` or ``"rejected"`` (a sample failed
    ``accept``)."""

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
    min_progress: float = 0.1
    """Over ``progress_window`` samples the distance to the projected end must shrink by
    this fraction of the distance the targets moved."""
    progress_window: int = 5
    end_tolerance: float = 1e-3

    def project(self, q0: np.ndarray, q1: np.ndarray,
                accept: Callable[[np.ndarray], bool] | None = None) -> ProjectedPath:
        """The projected samples of ``q0 -> q1`` (module docstring); with ``accept``, cut
        before the first sample that fails it (reason ``"rejected"``)."""
        model = self.constraints.model
        cs = self.constraints
        q0 = np.asarray(q0, dtype=float)
        q1 = np.asarray(q1, dtype=float)
        if not cs.is_satisfied(q0):
            return ProjectedPath(np.array([q0]), 0.0, False, "start not on the leaf")
        length = float(pin.distance(model, q0, q1))
        n = max(1, int(np.ceil(length / self.step)))
        w = self.progress_window
        samples = [q0]
        previous_target = q0
        # the end's projection is made when first needed (the progress window's first test
        # or the last target): a move that stops before (a jump, a rejected sample) does
        # without it
        end, goal = None, q1
        # progress is measured on the free coordinates: those follow the straight path,
        # an explicit output (an object following the arm) need not approach its end pose
        to_goal_history, step_history = [], []
        levels = None  # at the last sample, from its projection
        for k in range(1, n + 1):
            t = k / n
            target = pin.interpolate(model, q0, q1, t)
            if end is None and (k >= w or k == n):
                end = cs.project(q1, wrap_angles=False)
                goal = end.q if end.success else q1
            if k == n and end.success:
                # the last target is q1, projected above: Newton from the previous sample
                # would land on the leaf near it, not on it (at a coarse step, farther than
                # end_tolerance); the jump bound still decides whether the leaf leads there
                res = end
            else:
                res = cs.project(self._toward(samples[-1], target, levels), wrap_angles=False,
                                 with_levels=k < n)
            levels = res.levels
            if not res.success:
                return self._prefix(samples, (k - 1) / n, "projection failed")
            jump = float(pin.distance(model, samples[-1], res.q))
            step_k = float(pin.distance(model, previous_target, target))
            if jump > self.jump_factor * max(step_k, 1e-12) + 1e-9:
                return self._prefix(samples, (k - 1) / n, "jump")
            if accept is not None and not accept(res.q):
                return self._prefix(samples, (k - 1) / n, "rejected")
            samples.append(res.q)
            step_history.append(self._free_distance(previous_target, target))
            previous_target = target
            if end is None:
                continue
            to_goal_history.extend(self._free_distance(q, goal) for q in samples[len(to_goal_history):])
            to_goal = float(pin.distance(model, res.q, goal))
            # over a window, not per step: Newton may trade a little progress for staying
            # on the leaf
            if len(to_goal_history) > w and to_goal > self.end_tolerance and (
                to_goal_history[-1] > to_goal_history[-1 - w] - self.min_progress * sum(step_history[-w:])
            ):
                return self._prefix(samples, k / n, "no progress")
        if float(pin.distance(model, samples[-1], goal)) > self.end_tolerance:
            return self._prefix(samples, 1.0, "end not reached")
        return self._prefix(samples, 1.0, "complete")

    def _free_distance(self, a: np.ndarray, b: np.ndarray) -> float:
        cs = self.constraints
        d = cs.free_tangent(a, pin.difference(cs.model, a, b))
        return float(np.sqrt(d.dot(d)))  # np.linalg.norm's value, without its overhead

    def _toward(self, q: np.ndarray, target: np.ndarray, levels: list | None = None) -> np.ndarray:
        r"""The Newton guess for the next sample: from the previous sample ``q`` towards
        ``target`` along the leaf's tangent space, :math:`q \oplus (I - J^+ J)(target
        \ominus q)` (HPP's ``projectOnKernel``): aiming at the straight path's own point,
        not adding its increments, keeps the samples from drifting along the leaf.
        ``levels``: the constraints' levels at ``q`` when its projection returned them."""
        cs = self.constraints
        if not cs.implicit:
            return target  # substitution alone puts it on the leaf
        d = cs.free_tangent(q, pin.difference(cs.model, q, target))
        if levels is None:
            levels = cs.levels(q, jacobian=True)
        if levels:
            # contiguous (a column slice's products round differently)
            J = np.ascontiguousarray(levels[0][1]) if len(levels) == 1 else np.vstack([J for _, J in levels])
            if J.size:
                d = _on_kernel(J, d)
        # project() substitutes the explicit outputs at its start (from the same inputs)
        return cs.step(q, d, explicit=False)

    @staticmethod
    def _prefix(samples: list[np.ndarray], fraction: float, reason: str) -> ProjectedPath:
        return ProjectedPath(np.array(samples), float(fraction), reason == "complete", reason)


def _on_kernel(J: np.ndarray, d: np.ndarray) -> np.ndarray:
    r""":math:`(I - J^+ J)\,d`, the orthogonal projection of ``d`` on the kernel of ``J``:
    :math:`d - J^T (J J^T)^{-1} J d` for a wide ``J`` of full row rank (one small solve,
    a tenth of ``lstsq``'s cost), checked (finite, no longer than ``d``, in the kernel),
    else ``lstsq``'s minimum-norm solution (a singular or tall ``J``). The norms are
    square roots of dot products (what ``np.linalg.norm`` computes for a vector, without
    its overhead: this runs once per projected sample)."""
    Jd = J @ d
    if J.shape[0] < J.shape[1]:
        try:
            out = d - J.T @ np.linalg.solve(J @ J.T, Jd)
        except np.linalg.LinAlgError:
            out = None
        if out is not None:
            length = math.sqrt(float(out @ out))  # nan or inf when out is not finite
            residual = J @ out
            if (math.isfinite(length) and length <= math.sqrt(float(d @ d)) * (1.0 + 1e-9) + 1e-15
                    and math.sqrt(float(residual @ residual)) <= 1e-9 * (1.0 + math.sqrt(float(Jd @ Jd)))):
                return out
    return d - np.linalg.lstsq(J, Jd, rcond=1e-10)[0]

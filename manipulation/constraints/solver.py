r"""Hierarchical Newton-Raphson on the configuration Lie group.

At each iteration the step :math:`\delta` (on the free tangent columns) solves the levels
in priority order, each in the null space of those above, with Levenberg-Marquardt
damping :math:`\lambda_k = \mu \lVert e_k \rVert^2` (Yamashita-Fukushima: quadratic
convergence near a regular solution, bounded steps near singularities):

.. math:: \delta \mathrel{+}= A^T (A A^T + \lambda I)^{-1} (-e_k - J_k \delta), \quad
          A = J_k N, \quad N \leftarrow N - A^+ A,

then :math:`q \leftarrow \mathrm{clamp}(q \oplus \alpha\delta)` with a line search on
:math:`\phi(\alpha) = \lVert e \rVert^2` (Armijo's rule; after a rejected full step, one
try at the minimizer of the quadratic through :math:`\phi(0), \phi'(0), \phi(1)`, then
the damping is raised instead), and the explicit constraints are re-applied by
substitution. A coordinate at a joint bound that the step pushes outward is frozen for
that step (its column dropped and the step recomputed).
"""

from __future__ import annotations

import math
import re
import warnings
from dataclasses import dataclass, field
from typing import Protocol

import numpy as np


@dataclass(frozen=True)
class SolverSettings:
    error_threshold: float = 1e-4
    """Success when the Euclidean norm of the stacked error is below it (HPP: 1e-4)."""
    max_iterations: int = 40
    damping: float = 1e-2
    """Smallest :math:`\\mu` in :math:`\\lambda = \\mu \\lVert e \\rVert^2`. Levenberg-Marquardt
    adaptation: :math:`\\mu` is multiplied by 10 after a failed line search and divided by
    ``damping_decrease`` (down to this value) after a full step."""
    damping_decrease: float = 3.0
    min_step: float = 0.1
    """Smallest line-search step before the damping is raised instead."""
    max_damping: float = 1e6
    armijo: float = 1e-4
    stall_iterations: int = 2
    """Give up ("stalled") after this many iterations in a row that each reduce the error
    of the first unsatisfied level by less than ``stall_decrease`` (relative) or fail
    their line search: a local minimum, usually a singular configuration or a bound;
    0 disables. (On the bundled problems 2 rather than 3 loses at most half a point of
    success and saves 6-12 % of the evaluations.)"""
    stall_decrease: float = 0.01
    stall_window: int = 6
    stall_ratio: float = 0.5
    """Also give up when the first unsatisfied level's error is not below ``stall_ratio``
    times what it was ``stall_window`` iterations before (a slow creep along a bound:
    converging runs shrink it much faster); ``stall_window`` 0 disables."""
    line_search_tries: int = 2
    """Evaluations per iteration (the full step, then the minimizer of the quadratic
    model through it) before the step is rejected and the damping raised."""
    initial_damping: float = 0.1
    """:math:`\\mu` at the first iteration: a random start is far from the set, and longer
    first steps overshoot (on ur3-spheres' waypoint states, 0.1 rather than 0.01 takes
    10 % fewer evaluations and succeeds 1-6 points more often)."""
    max_step: float | None = None
    """Largest step (infinity norm of the tangent vector, rad or m), ``None``: no limit."""


@dataclass(frozen=True)
class SolverResult:
    """Outcome of one projection. ``q`` is the last iterate (bounds respected, explicit
    constraints applied) also when ``success`` is false."""

    success: bool
    q: np.ndarray
    residual: float
    iterations: int
    status: str
    """``"converged"``, ``"max_iterations"``, ``"stalled"`` (no descent at any damping) or
    ``"non_finite"`` (the constraints are not finite at the start)."""
    levels: list | None = field(default=None, repr=False, compare=False)
    """When converged and asked for (``solve(..., with_levels=True)``), the levels (error,
    Jacobian) at ``q`` as ``NewtonProblem.levels`` gives them: a caller moving on from
    ``q`` along the leaf's tangent space (the path projector) needs no evaluation of its
    own."""


class NewtonProblem(Protocol):
    """What :func:`solve` needs (implemented by ``ConstraintSet``)."""

    def start(self, q: np.ndarray) -> np.ndarray:
        """A copy of ``q`` clamped to the bounds, explicit constraints applied."""

    def levels(self, q: np.ndarray, jacobian: bool) -> list[tuple[np.ndarray, np.ndarray | None]]:
        """Per priority level, (error, Jacobian on the free columns)."""

    def jacobians(self, q: np.ndarray, levels: list) -> list[tuple[np.ndarray, np.ndarray]]:
        """``levels`` with their Jacobians, right after ``levels(q, jacobian=False)``
        gave them (the same as ``levels(q, jacobian=True)``)."""

    def step(self, q: np.ndarray, delta: np.ndarray) -> np.ndarray:
        """``q (+) delta`` on the free columns, clamped, explicit constraints applied."""

    def saturated(self, q: np.ndarray, delta: np.ndarray) -> np.ndarray | None:
        """Free columns at a bound that ``delta`` pushes outward (``None`` if none)."""


try:  # the gufunc behind np.linalg.solve, without its ~7 us of Python checks
    from numpy.linalg import _umath_linalg

    def _solve(A: np.ndarray, b: np.ndarray) -> np.ndarray:
        return _umath_linalg.solve1(A, b)

    # Without np.linalg.solve's error state (7 us a call, 14 us for np.errstate), a singular
    # or non-finite matrix gives NaN and a RuntimeWarning instead of an exception. The
    # callers check the step for NaN; the warning, raised from this module only, is noise.
    warnings.filterwarnings("ignore", category=RuntimeWarning, module=re.escape(__name__))

    _solve(np.eye(2), np.ones(2))
except Exception:  # pragma: no cover - another numpy layout

    def _solve(A: np.ndarray, b: np.ndarray) -> np.ndarray:
        try:
            return np.linalg.solve(A, b)
        except np.linalg.LinAlgError:
            return np.full(b.shape, np.nan)

_EYE = [np.eye(n) for n in range(64)]


def _eye(n: int) -> np.ndarray:
    return _EYE[n] if n < len(_EYE) else np.eye(n)


RELATIVE_DAMPING_FLOOR = 1e-12
"""Where a damped step is not finite, it is computed again with the damping at least this
fraction of the normal matrix's mean diagonal (see :func:`_finite_step`)."""


def _damped(M: np.ndarray, lam: float, floor: float) -> np.ndarray:
    """``M + lam' I`` for a normal matrix ``M``, ``lam' = lam + floor * mean(diag M)``."""
    k = M.shape[0]
    # the diagonal of the (contiguous) matrix through a strided view of its buffer
    M.ravel()[:: k + 1] += lam + floor * (M.diagonal().sum() / k) if floor else lam
    return M


def hierarchical_step(
    levels: list[tuple[np.ndarray, np.ndarray]], damping: float | list[float], n: int, floor: float = 0.0
) -> np.ndarray:
    """The damped prioritized Gauss-Newton step of size ``n`` (see module docstring);
    ``damping``: one damping for all levels or one per level; ``floor``: see
    :func:`_damped`."""
    delta = None
    N = None
    last = len(levels) - 1
    for k, (e, J) in enumerate(levels):
        if e.size == 0:
            continue
        lam = damping if isinstance(damping, float) else damping[k]
        r = -e if N is None else -e - J @ delta
        A = J if N is None else J @ N
        if N is None and k == last:
            # one level: a Cholesky-free normal-equation solve is the cheapest
            # (the damping keeps the matrix positive definite: no singular case)
            # (@, not ndarray.dot: on a column slice of a Jacobian, not contiguous, the two
            # round differently)
            m = A.shape[0]
            if m <= n:
                return A.T @ _solve(_damped(A @ A.T, lam, floor), r)
            return _solve(_damped(A.T @ A, lam, floor), A.T @ r)
        U, s, Vt = np.linalg.svd(A, full_matrices=False)
        step = Vt.T @ ((s / (s * s + lam)) * (U.T @ r))
        delta = step if delta is None else delta + step
        if k < last:
            rank = int(np.sum(s > 1e-10 * max(1.0, s[0] if s.size else 0.0)))
            V = Vt[:rank].T
            N = (_eye(n) if N is None else N) - V @ V.T
    return np.zeros(n) if delta is None else delta


def _finite_step(levels: list[tuple[np.ndarray, np.ndarray]], damping: list[float], n: int) -> np.ndarray | None:
    """:func:`hierarchical_step`, or ``None`` where it is not finite (a non-finite
    Jacobian). A level that is nearly satisfied (damping mu ||e||^2 about 0) with redundant
    rows, as two objects' placements on one surface give, makes an exactly singular normal
    matrix when its entries are large (an absolute 1e-12 is lost in rounding): that step
    is computed again with a damping relative to the matrix (:data:`RELATIVE_DAMPING_FLOOR`),
    so that the usual step pays nothing for the rare one."""
    for floor in (0.0, RELATIVE_DAMPING_FLOOR):
        try:
            delta = hierarchical_step(levels, damping, n, floor)
        except np.linalg.LinAlgError:  # the SVD of a non-finite matrix
            return None
        if math.isfinite(delta.dot(delta)):  # no NaN or infinity (the damping bounds it)
            return delta
    return None


def _level_norms2(levels) -> list[float]:
    # a non-finite error compares as "not better" in the line search (NaN < x is False)
    return [float(e.dot(e)) for e, _ in levels]


def _first_unsatisfied(norms2: list[float], threshold2: float) -> int | None:
    """The highest-priority level whose share of the error is above the threshold."""
    share = threshold2 / max(1, len(norms2))
    for k, n in enumerate(norms2):
        if n > share:
            return k
    return None


def _lexicographically_better(
    old: list[float], new: list[float], slopes: list[float], alpha: float, c: float, share: float
) -> bool:
    """Armijo at the first level that is not satisfied before and after the step; the
    levels above it must stay satisfied."""
    for k, (o, n) in enumerate(zip(old, new)):
        if o <= share and n <= share:
            continue
        if o <= share < n:
            return False
        return n < o and n <= o + c * alpha * min(slopes[k], 0.0)
    return True


def _backtrack(old: list[float], new: list[float], slopes: list[float], alpha: float, threshold2: float) -> float:
    r"""The minimizer of the quadratic through :math:`\phi(0)`, :math:`\phi'(0)` and
    :math:`\phi(\alpha)` of the first unsatisfied level's :math:`\phi = \lVert e_k
    \rVert^2` (clamped to :math:`[0.1, 0.5]\,\alpha`)."""
    k = _first_unsatisfied(old, threshold2)
    k = 0 if k is None else k
    f0, f1, g = old[k], new[k], min(slopes[k], 0.0)
    curvature = f1 - f0 - g * alpha
    a = -g * alpha * alpha / (2.0 * curvature) if curvature > 0.0 else 0.5 * alpha
    return min(max(a, 0.1 * alpha), 0.5 * alpha)


CONVERGING = 100.0
"""A Newton step from an error below this many times the threshold converges at once
(quadratic convergence: on the bundled problems, 99 % of such steps do; 2 % of those from
an error ten times larger)."""


def solve(
    problem: NewtonProblem, q0: np.ndarray, n_free: int, settings: SolverSettings,
    with_levels: bool = False,
) -> SolverResult:
    """Project ``q0`` with ``problem``'s constraints. Never raises on an infeasible problem:
    the result reports the residual. ``with_levels``: a success returns the levels at
    ``q`` (see :attr:`SolverResult.levels`).

    Success: the Euclidean norm of all levels' errors together is below the threshold.
    The line search and the stall test are lexicographic: a step must decrease the first
    level that is not yet satisfied (by Armijo's rule along its slope) and keep the levels
    above it satisfied.

    Jacobians are evaluated with the errors where they will likely be needed, else
    completed when they are (``NewtonProblem.jacobians``, from the same forward
    kinematics): without ``with_levels``, a start on the set needs none, nor a try from
    an error below :data:`CONVERGING` times the threshold (it converges at once).
    """
    threshold2 = settings.error_threshold**2
    converging2 = threshold2 * CONVERGING**2
    q = problem.start(q0)
    levels = problem.levels(q, jacobian=with_levels)
    with_jacobians = with_levels
    norms = _level_norms2(levels)
    if not math.isfinite(sum(norms)):
        return SolverResult(False, q, float("inf"), 0, "non_finite")
    share = threshold2 / max(1, len(norms))
    mu = max(settings.damping, settings.initial_damping)
    slow = 0
    history: list[tuple[int | None, float]] = []
    window, ratio2 = settings.stall_window, settings.stall_ratio**2
    for it in range(settings.max_iterations):
        norm2 = sum(norms)
        if norm2 <= threshold2:
            return SolverResult(True, q, math.sqrt(norm2), it, "converged",
                                problem.jacobians(q, levels) if with_levels else None)
        if n_free == 0:
            return SolverResult(False, q, math.sqrt(norm2), it, "stalled")
        k = _first_unsatisfied(norms, threshold2)
        if window:
            history.append((k, norms[k]))
            if len(history) > window:
                k_old, n_old = history[-1 - window]
                if k_old == k and norms[k] > ratio2 * n_old:
                    return SolverResult(False, q, math.sqrt(norm2), it, "stalled")
        if not with_jacobians:
            levels = problem.jacobians(q, levels)
            with_jacobians = True
        # each level damped by its own error: a level converges quadratically whatever
        # the (possibly infeasible) levels below it
        lam = [mu * n + 1e-12 for n in norms]
        delta = _finite_step(levels, lam, n_free)
        frozen = None if delta is None else problem.saturated(q, delta)
        if frozen is not None:
            masked = []
            for e, J in levels:
                J = J.copy()
                J[:, frozen] = 0.0
                masked.append((e, J))
            delta = _finite_step(masked, lam, n_free)
            if delta is not None:
                delta[frozen] = 0.0
        if delta is None:
            # a singular system or a non-finite Jacobian: a failed step, as a rejected line search
            mu *= 10.0
            slow += 1
            if (settings.stall_iterations and slow >= settings.stall_iterations) or mu > settings.max_damping:
                return SolverResult(False, q, math.sqrt(norm2), it + 1, "stalled")
            continue
        if settings.max_step is not None:
            # a trust region: big Gauss-Newton steps from far away jump into the bounds
            big = float(np.abs(delta).max())
            if big > settings.max_step:
                delta *= settings.max_step / big
        # slope of ||e_k||^2 along delta: 2 e_k . J_k delta
        slopes = [2.0 * float(e.dot(J.dot(delta))) for e, J in levels]
        alpha = 1.0
        accepted = False
        tries = 0
        jacobian_try = with_levels or norm2 > converging2
        while alpha >= settings.min_step and tries < settings.line_search_tries:
            tries += 1
            q_try = problem.step(q, delta if alpha == 1.0 else alpha * delta)  # 1.0 * x is x
            levels_try = problem.levels(q_try, jacobian=jacobian_try)
            norms_try = _level_norms2(levels_try)
            if _lexicographically_better(norms, norms_try, slopes, alpha, settings.armijo, share):
                accepted = True
                break
            alpha = _backtrack(norms, norms_try, slopes, alpha, threshold2)
        if accepted:
            if k is not None and norms_try[k] > norms[k] * (1.0 - settings.stall_decrease) ** 2:
                slow += 1
            else:
                slow = 0
            q, levels, norms = q_try, levels_try, norms_try
            with_jacobians = jacobian_try
            if alpha == 1.0:
                mu = max(settings.damping, mu / settings.damping_decrease)
            if settings.stall_iterations and slow >= settings.stall_iterations:
                norm2 = sum(norms)
                if norm2 > threshold2:
                    return SolverResult(False, q, math.sqrt(norm2), it + 1, "stalled")
        else:
            mu *= 10.0
            slow += 1  # no progress at all counts as slow progress
            if settings.stall_iterations and slow >= settings.stall_iterations:
                return SolverResult(False, q, math.sqrt(sum(norms)), it + 1, "stalled")
            if mu > settings.max_damping:
                return SolverResult(False, q, math.sqrt(sum(norms)), it + 1, "stalled")
    norm2 = sum(norms)
    success = norm2 <= threshold2
    status = "converged" if success else "max_iterations"
    levels = problem.jacobians(q, levels) if success and with_levels else None
    return SolverResult(success, q, math.sqrt(norm2), settings.max_iterations, status, levels)

"""The method's formula: damped pseudo-inverses with null-space projection."""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from manipulation.control.solvers.base import LevelEquation, SolverResult, residuals


def damped_pinv(A: np.ndarray, damping: float, rank_tol: float = 1e-9,
                null_space: bool = True) -> tuple[np.ndarray, np.ndarray | None]:
    r"""Damped pseudo-inverse :math:`A^{+}_\mu = V\,\mathrm{diag}(\sigma_i / (\sigma_i^2 + \mu^2))\,U^T`
    and the orthogonal projector on the null space of A, from the undamped rank (so that
    the projector stays exact while the inverse is damped); singular values under
    ``rank_tol`` (relative) count as zero. Without ``null_space`` (the last level of a
    hierarchy), no projector (None) and the thin decomposition."""
    U, s, Vt = np.linalg.svd(A, full_matrices=null_space)
    rank = int(np.sum(s > rank_tol * max(1.0, s[0] if len(s) else 0.0)))
    # directions below the rank threshold are numerical noise of the projection, not
    # small singular values: inverting them, even damped, would amplify the noise
    inv = np.where(np.arange(len(s)) < rank, s / (s**2 + damping**2), 0.0)
    pinv = (Vt[: len(s)].T * inv) @ U[:, : len(s)].T
    N = Vt[rank:].T @ Vt[rank:] if null_space else None
    return pinv, N


@dataclass
class PseudoInverseSolver:
    r"""Strict priorities in closed form, each level in the null space of those above:

    .. math::
        \dot q_0 = \dot q_{\mathrm{ref}}, \quad
        \dot q_k = \dot q_{k-1} + (J_k N_{k-1})^{+}\,(v_k - J_k\,\dot q_{k-1}), \quad
        N_k = N_{k-1} - (J_k N_{k-1})^{+}(J_k N_{k-1})

    with damped inverses (damping :math:`\mu`), then clipped to the bounds
    :math:`[l, u]` (the clipping may break the hierarchy; the QP cascade does not).
    :math:`\dot q_{\mathrm{ref}}` (default zero) is what the damped directions keep: the
    method's :math:`N u` term.

    The method has equality levels only. An inequality level (the CoM in its support
    polygon) is taken by one active-set pass: the hierarchy is solved without it; the rows
    that solution violates become equalities at the level's rank
    (:math:`a_i\dot q = b_i`, the CoM stopped on the shrunk edge) and the hierarchy is
    solved again. Rows that would only become violated through that second solution are
    not seen (the QP cascade keeps them all).
    """

    damping: float = 1e-2  # mu^2 equals the QP cascade's regularisation, so the two compare
    name: str = "pseudo_inverse"

    def reset(self) -> None:
        pass

    def solve(self, levels: list[LevelEquation], lower: np.ndarray, upper: np.ndarray,
              reference: np.ndarray | None = None) -> SolverResult:
        equalities = [lv for lv in levels if not lv.inequality]
        qdot = self._hierarchy(equalities, len(lower), reference)
        # the inequality rows that solution violates, as equalities, and the hierarchy
        # again (none violated: the same hierarchy, the same solution)
        if len(equalities) < len(levels) and any(len(_active_rows(lv, qdot).v) for lv in levels if lv.inequality):
            qdot = self._hierarchy([_active_rows(lv, qdot) for lv in levels], len(lower), reference)
        qdot = np.clip(qdot, lower, upper)
        return SolverResult(qdot, residuals(levels, qdot), (0,) * len(levels), True)

    def _hierarchy(self, levels: list[LevelEquation], n: int, reference: np.ndarray | None) -> np.ndarray:
        qdot = np.zeros(n) if reference is None else np.array(reference, dtype=float)
        N = np.eye(n)
        levels = [lv for lv in levels if len(lv.v)]
        for k, lv in enumerate(levels):
            JN = lv.J @ N
            last = k == len(levels) - 1
            pinv, null_JN = damped_pinv(JN, self.damping, null_space=not last)
            qdot = qdot + pinv @ (lv.v - lv.J @ qdot)
            if not last:  # the null space of [J_1; ...; J_k] within that of the levels above
                N = N @ null_JN
        return qdot


def _active_rows(lv: LevelEquation, qdot: np.ndarray) -> LevelEquation:
    """An equality level as it is; an inequality level as the equalities of the rows
    ``qdot`` violates."""
    if not lv.inequality:
        return lv
    active = lv.J @ qdot > lv.v
    return LevelEquation(lv.name, lv.J[active], lv.v[active])

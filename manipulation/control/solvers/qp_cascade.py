"""Strict priorities as a cascade of QPs (Kanoun et al. 2011, Escande et al. 2014),
solved with proxsuite's dense ProxQP."""

from __future__ import annotations

from dataclasses import dataclass, field

import numpy as np
from proxsuite import proxqp

from manipulation.control.solvers.base import LevelEquation, SolverResult, residuals

FEASIBILITY_TOL = 1e-7


def null_space_basis(A: np.ndarray, threshold: float = 1e-9) -> np.ndarray:
    """Orthonormal basis (n, n - r) of the right singular vectors of ``A`` (m, n) whose
    singular value is at most ``threshold``."""
    _, s, Vt = np.linalg.svd(A, full_matrices=True)
    rank = int(np.sum(s > threshold))
    return Vt[rank:].T


def aligned_basis(Z: np.ndarray, previous: np.ndarray | None) -> np.ndarray:
    r"""``Z R`` with the rotation R that brings it closest to ``previous`` (orthogonal
    Procrustes, :math:`R = U V^T` from :math:`Z^T Z_{prev} = U \Sigma V^T`). An SVD
    basis may flip or spin from one step to the next; aligned, the reduced variable z
    keeps its meaning and the previous solution stays a good warm start."""
    if previous is None or previous.shape != Z.shape or Z.shape[1] == 0:
        return Z
    if Z.shape[1] == 1:  # the rotation is a sign
        return Z if float(Z[:, 0] @ previous[:, 0]) >= 0.0 else -Z
    U, _, Vt = np.linalg.svd(Z.T @ previous)
    return Z @ (U @ Vt)


@dataclass
class QPCascade:
    r"""One QP per level, each keeping the optima of the levels above:

    .. math::
        \dot q_k = \arg\min_{\dot q}\ \tfrac12\|J_k\dot q - v_k\|^2 + \tfrac{\epsilon}{2}\|\dot q - \dot q_{\mathrm{ref}}\|^2
        \quad\text{s.t.}\quad J_i\,\dot q = J_i\,\dot q_{k-1}\ (i < k), \qquad l \le \dot q \le u

    This is the slack formulation: level k minimises its slack
    :math:`w_k = J_k\dot q - v_k`, and the slacks of the levels above are frozen at their
    optima :math:`w_i^* = J_i\dot q_{k-1} - v_i`, so a lower level that cannot be met keeps
    a large slack and cannot move an upper one.

    The regularisation is a damping: where :math:`J_k` is nearly singular, the solution
    goes to the reference :math:`\dot q_{\mathrm{ref}}` (zero, or the velocity the
    posture task asks for, so that a stretched arm keeps moving through its singularity
    as planned) rather than to large velocities.

    The equalities are eliminated rather than handed to the solver: with
    :math:`Z_{k-1}` an orthonormal basis of the null space of :math:`[J_1; \dots; J_{k-1}]`,
    :math:`\dot q = \dot q_{k-1} + Z_{k-1} z` and level k is a QP in z with the bounds as
    general inequalities :math:`l - \dot q_{k-1} \le Z_{k-1} z \le u - \dot q_{k-1}`. Each QP
    is feasible at z = 0 and smaller than the one with equalities, and the upper optima
    hold to machine precision. (Given the equalities directly, ProxQP reports feasible
    problems as primal infeasible once active bounds leave a segment or a point.) A level
    whose null space is empty is skipped. Iterations are capped, since ProxQP runs to
    ``max_iter`` without flagging infeasibility; a level whose capped iterate leaves the
    bounds is dropped (its upper levels' solution is kept). Each level's QP is kept
    between calls and warm-started with its previous solution.
    """

    regularization: float = 1e-4
    max_iter: int = 100
    max_iter_in: int = 30
    eps_abs: float = 1e-9
    name: str = "qp_cascade"
    _qps: dict[int, tuple[int, proxqp.dense.QP]] = field(default_factory=dict, repr=False)
    _bases: dict[int, np.ndarray] = field(default_factory=dict, repr=False)

    def reset(self) -> None:
        self._qps.clear()
        self._bases.clear()

    def _qp(self, level: int, d: int, n: int) -> tuple[proxqp.dense.QP, bool]:
        """The level's QP over d variables with n inequalities, and whether it is new."""
        kept = self._qps.get(level)
        if kept is not None and kept[0] == d:
            return kept[1], False
        qp = proxqp.dense.QP(d, 0, n)
        s = qp.settings
        s.eps_abs, s.eps_rel = self.eps_abs, 0.0
        s.max_iter, s.max_iter_in = self.max_iter, self.max_iter_in
        s.initial_guess = proxqp.InitialGuess.WARM_START_WITH_PREVIOUS_RESULT
        s.verbose = False
        self._qps[level] = (d, qp)
        return qp, True

    def solve(self, levels: list[LevelEquation], lower: np.ndarray, upper: np.ndarray,
              reference: np.ndarray | None = None) -> SolverResult:
        n = len(lower)
        qdot = np.clip(np.zeros(n), lower, upper)
        reference = np.zeros(n) if reference is None else reference
        Z = np.eye(n)
        iterations, solved = [], True
        for k, lv in enumerate(levels):
            if k > 0:
                Z = aligned_basis(Z, self._bases.get(k))
                self._bases[k] = Z
            d = Z.shape[1]
            if d == 0:
                iterations.append(0)
                continue
            JZ = lv.J @ Z
            H = JZ.T @ JZ + self.regularization * np.eye(d)
            g = -JZ.T @ (lv.v - lv.J @ qdot) - self.regularization * (Z.T @ (reference - qdot))
            qp, new = self._qp(k, d, n)
            # no equilibration: Z is orthonormal and H of order J^T J, and a preconditioner
            # computed once goes stale as Z turns (then ProxQP needs hundreds of iterations)
            if new:
                qp.init(H, g, None, None, Z, lower - qdot, upper - qdot, compute_preconditioner=False)
            else:
                qp.update(H, g, None, None, Z, lower - qdot, upper - qdot, update_preconditioner=False)
            qp.solve()
            info = qp.results.info
            iterations.append(int(info.iter))
            candidate = qdot + Z @ qp.results.x
            within = np.all(candidate >= lower - FEASIBILITY_TOL) and np.all(candidate <= upper + FEASIBILITY_TOL)
            solved &= bool(info.status == proxqp.PROXQP_SOLVED and within)
            if within:
                qdot = np.clip(candidate, lower, upper)
            if k + 1 < len(levels):
                Z = Z @ null_space_basis(JZ)
        return SolverResult(qdot, residuals(levels, qdot), tuple(iterations), solved)

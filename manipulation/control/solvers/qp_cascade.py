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

    An inequality level :math:`A\dot q \le b` (the CoM in its support polygon) is the
    QP in :math:`(z, s)`

    .. math:: \min\ \tfrac12\|s\|^2 + \tfrac{\epsilon}{2}\|z\|^2
              \quad\text{s.t.}\quad A(\dot q_{k-1} + Z z) - s \le b

    (the slack :math:`s \ge 0` only where the rows cannot all hold); its rows then stay,
    relaxed by :math:`s^*`, as inequalities of every level below, :math:`A Z z \le b +
    s^* - A\dot q`, and the null space is not reduced: below an inactive inequality the
    levels keep all their freedom, and an active one stops them at its bound.
    """

    regularization: float = 1e-4
    max_iter: int = 100
    max_iter_in: int = 30
    eps_abs: float = 1e-9
    name: str = "qp_cascade"
    _qps: dict[int, tuple[tuple[int, int], proxqp.dense.QP]] = field(default_factory=dict, repr=False)
    _bases: dict[int, np.ndarray] = field(default_factory=dict, repr=False)

    def reset(self) -> None:
        self._qps.clear()
        self._bases.clear()

    def _qp(self, level: int, d: int, n: int) -> tuple[proxqp.dense.QP, bool]:
        """The level's QP over d variables with n inequalities, and whether it is new."""
        kept = self._qps.get(level)
        if kept is not None and kept[0] == (d, n):
            return kept[1], False
        qp = proxqp.dense.QP(d, 0, n)
        s = qp.settings
        s.eps_abs, s.eps_rel = self.eps_abs, 0.0
        s.max_iter, s.max_iter_in = self.max_iter, self.max_iter_in
        s.initial_guess = proxqp.InitialGuess.WARM_START_WITH_PREVIOUS_RESULT
        s.verbose = False
        self._qps[level] = ((d, n), qp)
        return qp, True

    def solve(self, levels: list[LevelEquation], lower: np.ndarray, upper: np.ndarray,
              reference: np.ndarray | None = None) -> SolverResult:
        n = len(lower)
        qdot = np.clip(np.zeros(n), lower, upper)
        reference = np.zeros(n) if reference is None else reference
        Z = np.eye(n)
        kept_A, kept_b = np.zeros((0, n)), np.zeros(0)  # the inequality levels above, relaxed by their slacks
        iterations, solved = [], True
        for k, lv in enumerate(levels):
            if k > 0:
                Z = aligned_basis(Z, self._bases.get(k))
                self._bases[k] = Z
            d = Z.shape[1]
            if d == 0:
                iterations.append(0)
                continue
            C = np.vstack([Z, kept_A @ Z])
            lo = np.concatenate([lower - qdot, np.full(len(kept_b), -np.inf)])
            hi = np.concatenate([upper - qdot, kept_b - kept_A @ qdot])
            if lv.inequality:
                x, status, iters = self._solve_inequality(k, lv, Z, C, lo, hi, qdot, reference)
            else:
                x, status, iters = self._solve_equality(k, lv, Z, C, lo, hi, qdot, reference)
            iterations.append(iters)
            candidate = qdot + Z @ x
            within = bool(np.all(candidate >= lower - FEASIBILITY_TOL) and np.all(candidate <= upper + FEASIBILITY_TOL))
            solved &= bool(status == proxqp.PROXQP_SOLVED and within)
            if within:
                qdot = np.clip(candidate, lower, upper)
            if lv.inequality:
                slack = np.maximum(lv.J @ qdot - lv.v, 0.0)
                kept_A, kept_b = np.vstack([kept_A, lv.J]), np.concatenate([kept_b, lv.v + slack + FEASIBILITY_TOL])
            elif k + 1 < len(levels):
                Z = Z @ null_space_basis(lv.J @ Z)
        return SolverResult(qdot, residuals(levels, qdot), tuple(iterations), solved)

    def _solve_equality(self, k, lv, Z, C, lo, hi, qdot, reference):
        d = Z.shape[1]
        JZ = lv.J @ Z
        H = JZ.T @ JZ + self.regularization * np.eye(d)
        g = -JZ.T @ (lv.v - lv.J @ qdot) - self.regularization * (Z.T @ (reference - qdot))
        return self._run(k, H, g, C, lo, hi, d)

    def _solve_inequality(self, k, lv, Z, C, lo, hi, qdot, reference):
        d, m = Z.shape[1], len(lv.v)
        H = np.diag(np.concatenate([np.full(d, self.regularization), np.ones(m)]))
        g = np.concatenate([-self.regularization * (Z.T @ (reference - qdot)), np.zeros(m)])
        Cs = np.block([[C, np.zeros((len(C), m))], [lv.J @ Z, -np.eye(m)]])
        los = np.concatenate([lo, np.full(m, -np.inf)])
        his = np.concatenate([hi, lv.v - lv.J @ qdot])
        x, status, iters = self._run(k, H, g, Cs, los, his, d + m)
        return x[:d], status, iters

    def _run(self, k, H, g, C, lo, hi, d):
        """Solve (warm-started) the level's QP: min 1/2 x'Hx + g'x, lo <= C x <= hi."""
        qp, new = self._qp(k, d, len(C))
        # no equilibration: Z is orthonormal and H of order J^T J, and a preconditioner
        # computed once goes stale as Z turns (then ProxQP needs hundreds of iterations)
        lo, hi = np.maximum(lo, -1e20), np.minimum(hi, 1e20)
        if new:
            qp.init(H, g, None, None, C, lo, hi, compute_preconditioner=False)
        else:
            qp.update(H, g, None, None, C, lo, hi, update_preconditioner=False)
        qp.solve()
        info = qp.results.info
        return qp.results.x.copy(), info.status, int(info.iter)

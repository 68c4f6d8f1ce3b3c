"""Strict priorities as a cascade of QPs (Kanoun et al. 2011, Escande et al. 2014),
solved with proxsuite's dense ProxQP."""

from __future__ import annotations

from dataclasses import dataclass, field

import numpy as np
from proxsuite import proxqp

from manipulation.control.solvers.base import LevelEquation, SolverResult, residuals


@dataclass
class QPCascade:
    r"""One QP per level, each keeping the optima of the levels above:

    .. math::
        \dot q_k = \arg\min_{\dot q}\ \tfrac12\|J_k\dot q - v_k\|^2 + \tfrac{\epsilon}{2}\|\dot q\|^2
        \quad\text{s.t.}\quad J_i\,\dot q = J_i\,\dot q_{k-1}\ (i < k), \qquad l \le \dot q \le u

    This is the slack formulation: level k minimises its slack
    :math:`w_k = J_k\dot q - v_k`, and the slacks of the levels above are frozen at their
    optima :math:`w_i^* = J_i\dot q_{k-1} - v_i`. A lower level that cannot be met only
    keeps a large slack, it cannot move an upper one. Every QP is feasible by
    construction (:math:`\dot q_{k-1}` satisfies its constraints), and the iteration caps
    bound the time even so: proxsuite does not detect infeasibility, it runs to
    ``max_iter``. The QP of each level is kept between calls and warm-started with its
    previous solution; a change of dimensions rebuilds it.
    """

    regularization: float = 1e-6
    max_iter: int = 100
    max_iter_in: int = 30
    eps_abs: float = 1e-8
    name: str = "qp_cascade"
    _qps: dict[int, tuple[tuple[int, int], proxqp.dense.QP]] = field(default_factory=dict, repr=False)

    def reset(self) -> None:
        self._qps.clear()

    def _qp(self, level: int, n: int, n_eq: int) -> tuple[proxqp.dense.QP, bool]:
        """The level's QP and whether it is new (needs ``init`` rather than ``update``)."""
        kept = self._qps.get(level)
        if kept is not None and kept[0] == (n, n_eq):
            return kept[1], False
        qp = proxqp.dense.QP(n, n_eq, 0, True)
        s = qp.settings
        s.eps_abs, s.eps_rel = self.eps_abs, 0.0
        s.max_iter, s.max_iter_in = self.max_iter, self.max_iter_in
        s.initial_guess = proxqp.InitialGuess.WARM_START_WITH_PREVIOUS_RESULT
        s.verbose = False
        self._qps[level] = ((n, n_eq), qp)
        return qp, True

    def solve(self, levels: list[LevelEquation], lower: np.ndarray, upper: np.ndarray) -> SolverResult:
        n = len(lower)
        qdot = np.clip(np.zeros(n), lower, upper)
        above: list[np.ndarray] = []
        iterations, solved = [], True
        for k, lv in enumerate(levels):
            H = lv.J.T @ lv.J + self.regularization * np.eye(n)
            g = -lv.J.T @ lv.v
            A = np.vstack(above) if above else None
            b = A @ qdot if A is not None else None
            qp, new = self._qp(k, n, 0 if A is None else A.shape[0])
            if new:
                qp.init(H, g, A, b, None, None, None, lower, upper)
            else:
                qp.update(H, g, A, b, None, None, None, lower, upper)
            qp.solve()
            info = qp.results.info
            iterations.append(int(info.iter))
            solved &= info.status == proxqp.PROXQP_SOLVED
            # an unsolved level (iteration cap) still returns its best iterate; the bounds
            # are hard, so it is projected back onto them
            qdot = np.clip(qp.results.x, lower, upper)
            above.append(lv.J)
        return SolverResult(qdot, residuals(levels, qdot), tuple(iterations), solved)

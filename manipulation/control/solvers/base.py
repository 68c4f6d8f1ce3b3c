"""What a hierarchical solver is given and what it returns.

Level k asks for :math:`J_k \\dot q = v_k`, or :math:`J_k \\dot q \\le v_k` for an
inequality level (tasks of one level stacked, each row block scaled by the square root
of its weight); every level is subject to the hard bounds
:math:`l \\le \\dot q \\le u`. Level 1 has the highest priority.
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import Protocol

import numpy as np


@dataclass(frozen=True)
class LevelEquation:
    name: str
    J: np.ndarray  # (m, n)
    v: np.ndarray  # (m,)
    inequality: bool = False  # J qdot <= v instead of J qdot = v


def violation(lv: LevelEquation, qdot: np.ndarray) -> np.ndarray:
    """The level's residual rows: :math:`J\\dot q - v`, only the positive part for an inequality."""
    r = lv.J @ qdot - lv.v
    return np.maximum(r, 0.0) if lv.inequality else r


@dataclass(frozen=True)
class SolverResult:
    qdot: np.ndarray
    residuals: tuple[float, ...]  # ||J_k qdot - v_k|| per level
    iterations: tuple[int, ...]  # per level (0 for a closed-form solver)
    solved: bool  # every level reached its tolerance within its iteration cap


class HierarchicalSolver(Protocol):
    name: str

    def solve(self, levels: list[LevelEquation], lower: np.ndarray, upper: np.ndarray,
              reference: np.ndarray | None = None) -> SolverResult:
        """``reference``: the velocity kept where a level is damped (default zero)."""

    def reset(self) -> None:
        """Forget warm-start data (a new stack)."""


def residuals(levels: list[LevelEquation], qdot: np.ndarray) -> tuple[float, ...]:
    return tuple(float(np.linalg.norm(violation(lv, qdot))) for lv in levels)

"""Hierarchical solvers: a cascade of QPs, and damped pseudo-inverses with null-space projection."""

from manipulation.control.solvers.base import HierarchicalSolver, LevelEquation, SolverResult
from manipulation.control.solvers.pseudo_inverse import PseudoInverseSolver, damped_pinv
from manipulation.control.solvers.qp_cascade import QPCascade

__all__ = ["HierarchicalSolver", "LevelEquation", "PseudoInverseSolver", "QPCascade", "SolverResult", "damped_pinv"]


def make_solver(name: str) -> HierarchicalSolver:
    """``'hqp'`` (the QP cascade) or ``'pinv'`` (pseudo-inverses), as the problem file names them."""
    if name == "hqp":
        return QPCascade()
    if name == "pinv":
        return PseudoInverseSolver()
    raise ValueError(f"unknown solver '{name}' (known: hqp, pinv)")

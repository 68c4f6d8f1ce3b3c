"""Implicit constraints f(q) (compared to) rhs, row by row."""

from __future__ import annotations

from collections.abc import Sequence
from dataclasses import dataclass
from enum import Enum

import numpy as np

from .function import DifferentiableFunction


class Comparison(Enum):
    """How row i of f(q) is compared with the right-hand side."""

    EQUAL_TO_ZERO = "="
    """f_i(q) = 0: the rhs is always 0."""
    EQUALITY = "=rhs"
    """f_i(q) = rhs_i, rhs_i a parameter (set by hand or taken from a configuration)."""
    SUPERIOR = ">="
    """f_i(q) >= rhs_i."""
    INFERIOR = "<="
    """f_i(q) <= rhs_i."""


@dataclass(frozen=True)
class Implicit:
    """A numerical constraint: ``function`` with one :class:`Comparison` per row, solved
    at ``priority`` (0 first; lower levels are solved in the null space of higher ones).

    The error is :math:`e_i = f_i - r_i` on (in)equality rows, :math:`\\min(0, f_i - r_i)`
    on SUPERIOR rows and :math:`\\max(0, f_i - r_i)` on INFERIOR ones, so a satisfied
    inequality row contributes nothing (and its Jacobian row is dropped).
    """

    function: DifferentiableFunction
    comparison: tuple[Comparison, ...]
    priority: int = 0
    name: str = ""

    def __post_init__(self) -> None:
        comp = tuple(self.comparison)
        if len(comp) != self.function.output_size:
            raise ValueError(
                f"{self.function.name}: {len(comp)} comparisons for "
                f"{self.function.output_size} rows"
            )
        object.__setattr__(self, "comparison", comp)
        if not self.name:
            object.__setattr__(self, "name", self.function.name)
        codes = np.array([_CODE[c] for c in comp], dtype=np.int8)
        object.__setattr__(self, "_codes", codes)
        object.__setattr__(self, "_equality_rows", np.flatnonzero(codes == 1))
        object.__setattr__(self, "_has_inequality", bool(np.any(codes >= 2)))
        object.__setattr__(self, "_all_zero", bool(np.all(codes == 0)))

    @classmethod
    def equal_to_zero(cls, function: DifferentiableFunction, priority: int = 0, name: str = ""):
        """All rows f(q) = 0."""
        return cls(function, (Comparison.EQUAL_TO_ZERO,) * function.output_size, priority, name)

    @classmethod
    def equality(cls, function: DifferentiableFunction, priority: int = 0, name: str = ""):
        """All rows f(q) = rhs, rhs a parameter: a foliation, one leaf per rhs."""
        return cls(function, (Comparison.EQUALITY,) * function.output_size, priority, name)

    @classmethod
    def with_rows(
        cls,
        function: DifferentiableFunction,
        comparison: Sequence[Comparison],
        priority: int = 0,
        name: str = "",
    ):
        return cls(function, tuple(comparison), priority, name)

    @property
    def size(self) -> int:
        return self.function.output_size

    @property
    def has_inequality(self) -> bool:
        """Whether some row is SUPERIOR or INFERIOR (its Jacobian rows then vanish where the
        inequality holds)."""
        return self._has_inequality

    @property
    def parameterizable(self) -> bool:
        """Whether some row has a parameter rhs (EQUALITY)."""
        return len(self._equality_rows) > 0

    def default_rhs(self) -> np.ndarray:
        return np.zeros(self.size)

    def rhs_from_value(self, value: np.ndarray, rhs: np.ndarray | None = None) -> np.ndarray:
        """The rhs of the leaf through a configuration of value ``value``: EQUALITY rows take
        the value, the other rows keep ``rhs`` (0 by default)."""
        out = self.default_rhs() if rhs is None else np.array(rhs, dtype=float)
        out[self._equality_rows] = value[self._equality_rows]
        return out

    def error(self, value: np.ndarray, rhs: np.ndarray) -> np.ndarray:
        if self._all_zero:
            return value  # the rhs of f = 0 rows is 0
        e = value - rhs
        if self._has_inequality:
            codes = self._codes
            e = np.where(codes == 2, np.minimum(e, 0.0), e)
            e = np.where(codes == 3, np.maximum(e, 0.0), e)
        return e

    def checked_rhs(self, rhs: np.ndarray) -> np.ndarray:
        """``rhs`` as a float vector of the right size, 0 on EQUAL_TO_ZERO rows."""
        out = np.array(rhs, dtype=float).reshape(-1)
        if out.shape != (self.size,):
            raise ValueError(f"{self.name}: rhs of size {out.size}, expected {self.size}")
        out[self._codes == 0] = 0.0
        return out


_CODE = {
    Comparison.EQUAL_TO_ZERO: 0,
    Comparison.EQUALITY: 1,
    Comparison.SUPERIOR: 2,
    Comparison.INFERIOR: 3,
}

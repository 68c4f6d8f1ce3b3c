"""Task gains: how fast an error is driven to zero, ``e' = -lambda(e) e``."""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np


@dataclass(frozen=True)
class ConstantGain:
    """:math:`\\lambda(e) = \\lambda_0`."""

    value: float

    def __post_init__(self) -> None:
        if self.value < 0:
            raise ValueError(f"a gain is non-negative, got {self.value}")

    def __call__(self, e: np.ndarray) -> float:
        return self.value

    def describe(self) -> dict:
        return {"type": "constant", "value": self.value}


@dataclass(frozen=True)
class AdaptiveGain:
    r"""The Stack of Tasks' adaptive gain: high near convergence, low for large errors,
    so that a large initial error does not produce a large velocity.

    .. math::
        \lambda(e) = (\lambda_0 - \lambda_\infty)\,
            \exp\!\left(-\frac{\lambda'_0}{\lambda_0 - \lambda_\infty}\,\|e\|\right)
            + \lambda_\infty

    :math:`\lambda_0` is the gain at zero error, :math:`\lambda_\infty` the gain for an
    infinite error, :math:`\lambda'_0` the magnitude of the slope at zero.
    """

    at_zero: float
    at_infinity: float
    slope_at_zero: float

    def __post_init__(self) -> None:
        if not self.at_zero > self.at_infinity >= 0 or self.slope_at_zero <= 0:
            raise ValueError(
                "an adaptive gain needs at_zero > at_infinity >= 0 and slope_at_zero > 0, "
                f"got {self.at_zero}, {self.at_infinity}, {self.slope_at_zero}")

    def __call__(self, e: np.ndarray) -> float:
        a = self.at_zero - self.at_infinity
        return a * math.exp(-self.slope_at_zero / a * float(np.linalg.norm(e))) + self.at_infinity

    def describe(self) -> dict:
        return {"type": "adaptive", "at_zero": self.at_zero, "at_infinity": self.at_infinity,
                "slope_at_zero": self.slope_at_zero}


Gain = ConstantGain | AdaptiveGain

from __future__ import annotations

import numpy as np
import pytest

from manipulation.control import AdaptiveGain, ConstantGain


def test_adaptive_gain_ends_and_slope():
    g = AdaptiveGain(at_zero=12.0, at_infinity=4.0, slope_at_zero=40.0)
    assert g(np.zeros(6)) == pytest.approx(12.0)
    assert g(np.full(6, 10.0)) == pytest.approx(4.0, abs=1e-9)
    h = 1e-7
    assert (g(np.array([h])) - g(np.array([0.0]))) / h == pytest.approx(-40.0, rel=1e-5)
    assert g(np.array([0.1])) > g(np.array([0.2])) > 4.0


def test_gain_parameters_are_checked():
    with pytest.raises(ValueError):
        AdaptiveGain(4.0, 12.0, 1.0)
    with pytest.raises(ValueError):
        ConstantGain(-1.0)

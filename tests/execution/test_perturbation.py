"""Perturbations: reading them, applying them on the support, drawing them in a range."""

from __future__ import annotations

import math

import numpy as np
import pinocchio as pin
import pytest

from manipulation.execution import parse_perturbation, parse_range, random_perturbation
from manipulation.execution.perturbation import BadPerturbation


def test_parse_and_apply() -> None:
    p = parse_perturbation("box:0.02,-0.01,10deg", ["box"])
    pose = pin.SE3(pin.utils.rpyToMatrix(0, 0, 0.5), np.array([0.4, 0.1, 0.025]))
    moved = p.apply(pose)
    assert np.allclose(moved.translation, [0.42, 0.09, 0.025])
    assert math.isclose(pin.utils.matrixToRpy(moved.rotation)[2], 0.5 + math.radians(10))
    assert parse_perturbation(p.text(), ["box"]).dyaw == pytest.approx(p.dyaw, abs=1e-4)


@pytest.mark.parametrize("text", ["box", "box:0.1,0.2", "cup:0,0,0", "box:a,0,0"])
def test_bad_perturbations_name_the_fix(text: str) -> None:
    with pytest.raises(BadPerturbation, match="perturb") as e:
        parse_perturbation(text, ["box"])
    assert e.value.exit_code == 2


def test_random_draws_stay_in_the_range() -> None:
    shift, turn = parse_range("0.03,15deg")
    assert turn == pytest.approx(math.radians(15))
    rng = np.random.default_rng(0)
    draws = [random_perturbation("box", shift, turn, rng) for _ in range(200)]
    assert max(math.hypot(p.dx, p.dy) for p in draws) <= 0.03
    assert max(abs(p.dyaw) for p in draws) <= turn
    assert max(math.hypot(p.dx, p.dy) for p in draws) > 0.025  # the range is used, not a corner of it
    with pytest.raises(BadPerturbation):
        parse_range("0.03")

from __future__ import annotations

import numpy as np
import pinocchio as pin
import pytest

from manipulation.control.measurement import MeasurementBlender

MODEL = pin.SE3(np.eye(3), np.array([0.5, 0.0, 0.02]))
SEEN = pin.SE3(pin.rpy.rpyToMatrix(0, 0, 0.2), np.array([0.52, 0.01, 0.02]))


def test_a_measurement_fades_in_and_out():
    b = MeasurementBlender(blend_time=0.1)
    assert b.blend(["box"], lambda _: MODEL, {}, 0.0) == {}
    half = b.blend(["box"], lambda _: MODEL, {"box": SEEN}, 0.05)["box"]
    midpoint = MODEL * pin.exp6(0.5 * pin.log6(MODEL.actInv(SEEN)).vector)
    assert half.isApprox(midpoint)
    assert b.blend(["box"], lambda _: MODEL, {"box": SEEN}, 0.2)["box"].isApprox(SEEN)
    # lost: the last estimate fades back to the model
    assert b.weight("box") == 1.0
    assert b.blend(["box"], lambda _: MODEL, {}, 0.25)["box"].isApprox(midpoint)
    assert b.blend(["box"], lambda _: MODEL, {}, 0.4) == {}


def test_the_first_measurement_of_a_run_is_taken_at_once():
    b = MeasurementBlender(blend_time=0.1)
    assert b.blend(["box"], lambda _: MODEL, {"box": SEEN}, 0.0)["box"].isApprox(SEEN)
    assert b.weight("box") == pytest.approx(1.0)

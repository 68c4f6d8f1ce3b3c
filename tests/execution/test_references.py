"""References that take in the error found at a segment's start."""

from __future__ import annotations

import numpy as np
import pinocchio as pin

from manipulation.control import PoseInterpolation
from manipulation.execution.references import OffsetReference


def base():
    a = pin.SE3(pin.utils.rpyToMatrix(0.1, -0.2, 0.3), np.array([0.2, 0.0, 0.3]))
    b = pin.SE3(pin.utils.rpyToMatrix(0.0, 0.4, -0.1), np.array([0.5, 0.1, 0.2]))
    return PoseInterpolation(a, b, 1.0, 3.0)


def offset_of(pose: pin.SE3, ref: pin.SE3) -> np.ndarray:
    return pin.log6(ref.actInv(pose)).vector


def test_starts_at_the_measured_pose_and_fades_to_the_plan() -> None:
    b = base()
    xi = np.array([0.03, -0.02, 0.01, 0.0, 0.0, 0.26])
    ref = OffsetReference(b, xi, fade=(1.0, 3.0))
    measured = b(1.0)[0] * pin.exp6(xi)
    assert np.allclose(offset_of(ref(1.0)[0], measured), 0.0, atol=1e-12)
    assert np.allclose(offset_of(ref(3.0)[0], b(3.0)[0]), 0.0, atol=1e-12)
    mid = np.linalg.norm(offset_of(ref(2.0)[0], b(2.0)[0]))
    assert 0.1 * np.linalg.norm(xi) < mid < 0.9 * np.linalg.norm(xi)


def test_kept_offset_applies_the_planned_motion_from_the_start() -> None:
    b = base()
    xi = np.array([0.03, 0.0, 0.0, 0.0, 0.0, 0.2])
    ref = OffsetReference(b, xi)
    # planned displacement in frame a, applied from where the frames are
    planned = b(2.5)[0] * b(1.0)[0].inverse()
    actual = ref(2.5)[0] * ref(1.0)[0].inverse()
    assert np.allclose(planned.homogeneous, actual.homogeneous, atol=1e-12)


def test_twist_is_the_derivative_of_the_pose() -> None:
    ref = OffsetReference(base(), np.array([0.02, 0.01, -0.03, 0.1, -0.05, 0.2]), fade=(1.2, 2.8))
    for t in (1.5, 2.0, 2.6):
        h = 1e-6
        T, V = ref(t)
        numeric = pin.log6(T.actInv(ref(t + h)[0])).vector / h
        assert np.allclose(V, numeric, atol=1e-4), (t, V, numeric)

"""Transition-task references that start from where the world actually is.

The plan believes the object is where it planned it; the measured world differs (a
perturbed object, a grasp a few millimetres off). At the start of a segment the
transition task's error is then :math:`E_0 = T^*(t_0)^{-1} M(q_0) \\ne I`; driven by the
gain alone, it would make the command jump. The reference takes that error in:

.. math::
    T^*_c(t) = T^*(t)\\,\\exp\\!\\left(\\phi(t)\\,\\xi_0\\right), \\qquad \\xi_0 = \\log_6 E_0,
    \\qquad
    V^*_c = \\mathrm{Ad}_{\\exp(\\phi\\xi_0)^{-1}} V^* + \\dot\\phi\\,\\xi_0

so the error is zero at :math:`t_0`. With ``fade``, :math:`\\phi` goes from 1 to 0 with a
minimum-jerk timing over the window: the feed-forward brings the frames to the planned
relative pose (a grasp corrected against the measured handle, an object brought to its
planned place whatever the grasp). Without, :math:`\\phi = 1`: the planned motion is
applied from where the frames are (a lift straight up from where the object lies, a
retreat straight back from where the handle is).
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
import pinocchio as pin

from manipulation.control.trajectory import PoseReference


def min_jerk(tau: float) -> tuple[float, float]:
    """:math:`s(\\tau) = 10\\tau^3 - 15\\tau^4 + 6\\tau^5` and :math:`ds/d\\tau`, with τ clamped to [0, 1]."""
    tau = min(max(tau, 0.0), 1.0)
    return tau**3 * (10 - 15 * tau + 6 * tau**2), 30 * tau**2 * (1 - tau) ** 2


@dataclass(frozen=True)
class OffsetReference:
    """``base`` right-multiplied by :math:`\\exp(\\phi(t)\\xi_0)` (module docstring);
    ``fade = (t_from, t_to)`` or ``None`` to keep the offset."""

    base: PoseReference
    offset: np.ndarray  # xi_0 (6,), linear then angular, in frame b at the planned pose
    fade: tuple[float, float] | None = None

    def _phi(self, t: float) -> tuple[float, float]:
        if self.fade is None:
            return 1.0, 0.0
        t0, t1 = self.fade
        if t1 <= t0:
            return (0.0, 0.0) if t >= t1 else (1.0, 0.0)
        s, ds = min_jerk((t - t0) / (t1 - t0))
        return 1.0 - s, -ds / (t1 - t0)

    def __call__(self, t: float) -> tuple[pin.SE3, np.ndarray]:
        T, V = self.base(t)
        phi, dphi = self._phi(t)
        if phi == 0.0:
            return T, V
        B = pin.exp6(phi * self.offset)
        return T * B, B.inverse().action @ V + dphi * self.offset

    def describe(self) -> dict:
        return {**self.base.describe(), "start_offset": [float(x) for x in self.offset],
                "offset": "kept" if self.fade is None else {"fades_from": self.fade[0], "to": self.fade[1]}}

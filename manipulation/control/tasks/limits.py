"""Joint position and velocity limits: the hard top level, as bounds on the command."""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
import pinocchio as pin

from manipulation.control.state import ControlState

UNBOUNDED = 1e10  # limits beyond this are treated as absent (pinocchio's default is 1.8e308)
BRAKING = 10.0  # /s: a joint may decelerate at this many times its velocity limit per second near a limit


@dataclass(frozen=True)
class JointLimits:
    r"""Velocity bounds on the robot joints for one control period :math:`\Delta t`:

    .. math::
        \max\!\left(-\dot q_{\max},\ \gamma\,\frac{q_{\min} - q}{\Delta t}\right)
        \le \dot q \le
        \min\!\left(\dot q_{\max},\ \gamma\,\frac{q_{\max} - q}{\Delta t}\right)

    so that one explicit Euler step :math:`q + \dot q\,\Delta t` never leaves
    :math:`[q_{\min}, q_{\max}]`; :math:`\gamma \in (0, 1]` slows the approach to a limit.
    Joints whose configuration is not one scalar (continuous joints) only get the
    velocity bound.
    """

    lower: np.ndarray  # (nv,) position limits per velocity variable, -inf where none
    upper: np.ndarray
    velocity: np.ndarray  # (nv,) max |qdot|
    idx_q: np.ndarray  # (nv,) configuration index of each velocity variable, -1 where none
    period: float
    gain: float = 0.5
    names: tuple[str, ...] = ()  # joint of each velocity variable, for reading the dump

    @classmethod
    def from_model(cls, model: pin.Model, nv: int, period: float, default_velocity: float = 2.0, gain: float = 0.5) -> JointLimits:
        """Limits of the first ``nv`` velocity variables of ``model`` (the robots)."""
        if period <= 0 or not 0 < gain <= 1:
            raise ValueError(f"joint limits need period > 0 and 0 < gain <= 1, got {period}, {gain}")
        lower, upper = np.full(nv, -np.inf), np.full(nv, np.inf)
        idx_q = np.full(nv, -1)
        names = [""] * nv
        for jid, j in enumerate(model.joints):
            if jid == 0 or j.idx_v >= nv or j.nv == 0:
                continue
            for k in range(j.nv):
                names[j.idx_v + k] = model.names[jid] if j.nv == 1 else f"{model.names[jid]}[{k}]"
            if j.nq == j.nv:
                for k in range(j.nv):
                    iq, iv = j.idx_q + k, j.idx_v + k
                    lo, hi = model.lowerPositionLimit[iq], model.upperPositionLimit[iq]
                    lower[iv] = lo if abs(lo) < UNBOUNDED else -np.inf
                    upper[iv] = hi if abs(hi) < UNBOUNDED else np.inf
                    idx_q[iv] = iq
        velocity = np.array(model.velocityLimit[:nv], dtype=float)
        velocity[~(np.isfinite(velocity) & (velocity > 0) & (velocity < UNBOUNDED))] = default_velocity
        return cls(lower, upper, velocity, idx_q, period, gain, tuple(names))

    def bounds(self, state: ControlState) -> tuple[np.ndarray, np.ndarray]:
        """``(l, u)`` with ``l <= u`` even when ``q`` is already past a limit (then the
        command may only move back)."""
        q = state.q[np.maximum(self.idx_q, 0)]
        scale = self.gain / self.period
        # an infinite limit stays infinite after the shift and scale (q is finite)
        lo = np.maximum(-self.velocity, scale * (self.lower - q))
        hi = np.minimum(self.velocity, scale * (self.upper - q))
        # and slow enough to stop before the limit at BRAKING: the servos lag the command,
        # and a joint commanded to the limit at full speed went 1 cm past it
        braking = 2.0 * BRAKING * self.velocity
        lo = np.maximum(lo, -np.sqrt(braking * np.maximum(q - self.lower, 0.0)))
        hi = np.minimum(hi, np.sqrt(braking * np.maximum(self.upper - q, 0.0)))
        lo = np.minimum(lo, self.velocity)
        hi = np.maximum(hi, -self.velocity)
        return np.minimum(lo, hi), np.maximum(lo, hi)

    def describe(self) -> dict:
        def finite(a: np.ndarray) -> list:
            return [float(x) if np.isfinite(x) else None for x in a]
        return {"name": "joint_limits", "type": "joint_limits", "period": self.period, "gain": self.gain,
                "joints": list(self.names), "lower": finite(self.lower), "upper": finite(self.upper), "velocity": finite(self.velocity)}

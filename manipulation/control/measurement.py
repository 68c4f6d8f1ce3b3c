"""Blending measured object poses (vision) with modelled ones, so that a marker seen or
lost changes the command continuously."""

from __future__ import annotations

from collections.abc import Mapping
from dataclasses import dataclass, field

import numpy as np
import pinocchio as pin


@dataclass
class MeasurementBlender:
    r"""Per object a weight :math:`w \in [0, 1]` that ramps to 1 while a measurement comes
    and back to 0 when it stops (over ``blend_time`` seconds). The pose the tasks see is

    .. math:: M = M_{\mathrm{model}}\ \exp\!\left(w\,\log_6(M_{\mathrm{model}}^{-1} M_{\mathrm{meas}})\right)

    where :math:`M_{\mathrm{meas}}` is the last measurement (kept while the weight decays).
    """

    blend_time: float = 0.1
    _weight: dict[str, float] = field(default_factory=dict)
    _last: dict[str, pin.SE3] = field(default_factory=dict)
    _t: float | None = None

    def reset(self) -> None:
        self._weight.clear()
        self._last.clear()
        self._t = None

    def weight(self, obj: str) -> float:
        return self._weight.get(obj, 0.0)

    def blend(self, modelled: Mapping[str, pin.SE3], measured: Mapping[str, pin.SE3], t: float) -> dict[str, pin.SE3]:
        """Poses of the objects of ``modelled`` as the tasks should see them at ``t``."""
        dt = 0.0 if self._t is None else max(t - self._t, 0.0)
        self._t = t
        step = 1.0 if self.blend_time <= 0 else dt / self.blend_time
        out = {}
        for obj, M_model in modelled.items():
            seen = obj in measured
            if seen:
                self._last[obj] = measured[obj]
            w = self._weight.get(obj, 0.0)
            # the first measurement of a run is taken as it is: there is no command yet to keep continuous
            w = 1.0 if seen and self._weight.get(obj) is None and dt == 0.0 else float(np.clip(w + (step if seen else -step), 0.0, 1.0))
            self._weight[obj] = w
            if w == 0.0 or obj not in self._last:
                out[obj] = M_model
            else:
                xi = pin.log6(M_model.actInv(self._last[obj])).vector
                out[obj] = M_model * pin.exp6(w * xi)
        return out

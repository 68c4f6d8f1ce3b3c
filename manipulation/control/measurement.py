"""Blending measured object poses (vision) with modelled ones, so that a marker seen or
lost changes the command continuously."""

from __future__ import annotations

from collections.abc import Callable, Iterable, Mapping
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

    def blend(self, objects: Iterable[str], modelled: Callable[[str], pin.SE3], measured: Mapping[str, pin.SE3],
              t: float) -> dict[str, pin.SE3]:
        """Poses at ``t`` of the objects that differ from their model (weight above 0);
        ``modelled(obj)`` gives the modelled pose, asked for only while blending."""
        dt = 0.0 if self._t is None else max(t - self._t, 0.0)
        self._t = t
        step = 1.0 if self.blend_time <= 0 else dt / self.blend_time
        out = {}
        for obj in objects:
            seen = obj in measured
            if seen:
                self._last[obj] = measured[obj]
            w = self._weight.get(obj)
            # the first measurement of a run is taken as it is: there is no command yet to keep continuous
            w = 1.0 if seen and w is None and dt == 0.0 else float(np.clip((w or 0.0) + (step if seen else -step), 0.0, 1.0))
            self._weight[obj] = w
            if w == 1.0:
                out[obj] = self._last[obj]
            elif w > 0.0:
                M_model = modelled(obj)
                out[obj] = M_model * pin.exp6(w * pin.log6(M_model.actInv(self._last[obj])).vector)
        return out

"""The numerical form of the balance constraints (:class:`~manipulation.graph.Balance`):
implicit, equal to their value at init (a pose, a relative pose, the centre of mass in
the first foot's frame) or, for the support polygon, an inequality per edge."""

from __future__ import annotations

import numpy as np
import pinocchio as pin

from manipulation.constraints import Comparison, Implicit, RelativeTransformation
from manipulation.constraints.com import ComInFoot, ComInPolygon
from manipulation.graph import Balance
from manipulation.scene import Scene

ON_GROUND = (False, False, True, True, True, False)  # height and tilt
IN_PLANE = (True, True, False, False, False, True)  # x, y and yaw


def balance_implicit(scene: Scene, c: Balance) -> Implicit:
    """The implicit constraint of ``c``, its value taken at ``scene.q_init``."""
    model, info = scene.model, scene.balance[c.robot]
    data = model.createData()
    pin.framesForwardKinematics(model, data, scene.q_init)
    frames = [model.getFrameId(f) for f in c.frames]
    if c.kind in ("foot-pose", "foot-on-ground"):
        mask = (True,) * 6 if c.kind == "foot-pose" else ON_GROUND
        f = RelativeTransformation(model, None, frames[0], M_a=data.oMf[frames[0]].copy(), mask=mask, name=c.name)
        return Implicit.equal_to_zero(f, name=c.name)
    if c.kind == "feet-relative":
        initial = data.oMf[frames[0]].actInv(data.oMf[frames[1]])
        f = RelativeTransformation(model, frames[0], frames[1], M_b=initial.inverse(), mask=IN_PLANE, name=c.name)
        return Implicit.equal_to_zero(f, name=c.name)
    if c.kind == "relative-com":
        probe = ComInFoot(model, info.root_joint, frames[0])
        f = ComInFoot(model, info.root_joint, frames[0], probe.value(scene.q_init), name=c.name)
        return Implicit.equal_to_zero(f, name=c.name)
    f = ComInPolygon(model, info.root_joint, frames[0], info.normals, info.offsets, name=c.name)
    return Implicit.with_rows(f, [Comparison.INFERIOR] * f.output_size, name=c.name)


def balance_residuals(scene: Scene, q: np.ndarray, constraints) -> dict[str, float]:
    """Each balance constraint's error at ``q`` (inequalities: how far outside)."""
    out = {}
    for c in constraints:
        imp = balance_implicit(scene, c)
        v = imp.function.value(q)
        out[c.name] = float(np.max(v, initial=0.0)) if c.kind == "com-in-support" else float(np.linalg.norm(v))
    return out

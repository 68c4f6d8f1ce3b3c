r"""Balance of a standing robot, the top of its stacks: each foot's pose held (equality)
and its centre of mass over the support polygon (inequality).

Feet: :math:`e = \log_6({}^oM_f^{*-1}\,{}^oM_f)`, :math:`J = J_{\log_6}\,J_f` with
:math:`{}^oM_f^*` the foot's pose where it stands as the segment starts (the plan keeps it
at its init, ``fixed_feet``; in the simulator the soles settle 1 to 2 mm into the floor's
contact under the robot's weight, and a reference at the plan's init, which no leg motion
can reach, pulled the whole body: romeo_placard stood about 5 mm below its plan).

Centre of mass: with :math:`r(q)` the CoM of the robot's own bodies in the first foot's
frame (``constraints/com.py``) and :math:`N p \le b` the support polygon shrunk by the
margin (``scene/balance.py``), the velocity damper

.. math:: N\,\frac{\partial r_{xy}}{\partial q}\,\dot q \;\le\; \lambda\,(b - N r_{xy})

lets the CoM move freely inside and approach an edge no faster than :math:`\lambda`
times its distance, so it stops at the shrunk edge (a row already outside is pushed back
in at the same rate). The floating base's six columns are in :math:`\dot q`: the
controller computes the whole body's velocity, base included, and the feet rows make the
base move only as the legs push it.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
import pinocchio as pin

from manipulation.constraints.com import ComInPolygon
from manipulation.control.gains import ConstantGain, Gain
from manipulation.control.state import ControlState
from manipulation.control.tasks.system import BasePoseTask, SystemTask

COM_DAMPER_GAIN = 5.0  # 1/s: how fast the CoM may close on an edge, per metre of distance


class FootContactTask(BasePoseTask):
    """A foot's world pose held where it stands (6 rows, equality)."""

    def describe(self) -> dict:
        return {**super().describe(), "type": "foot_contact"}


class _StateKinematics:
    """What :class:`ComInPolygon` reads, taken from a control step's state: the
    configuration, frame placements and LOCAL frame Jacobians."""

    def __init__(self, state: ControlState) -> None:
        self.state = state
        self.q = state.q

    def placement(self, frame: int) -> pin.SE3:
        return self.state.placement(frame)

    def local_jacobian(self, frame: int) -> np.ndarray:
        # every column (the CoM Jacobian has them all); the task keeps the robot's
        return pin.getFrameJacobian(self.state.model, self.state.data, frame, pin.LOCAL)


@dataclass(frozen=True)
class ComInSupportTask(SystemTask):
    r"""The CoM's projection inside the support polygon shrunk by ``margin``: one
    inequality row per edge, :math:`A\dot q \le u` (see the module)."""

    name: str
    function: ComInPolygon  # N r_xy - b, b already shrunk by the margin
    margin: float
    gain: Gain = ConstantGain(COM_DAMPER_GAIN)
    weight: float = 1.0
    inequality = True

    def linear_inequality(self, state: ControlState) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """``(A, u, g)``: :math:`A\\dot q \\le u` with :math:`g = N r_{xy} - b` (<= 0 inside)."""
        g, J = self.function.evaluate(_StateKinematics(state), True)
        return J[:, : state.nv], -self.gain(g) * g, g

    def linear_equation(self, state: ControlState) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        return self.linear_inequality(state)

    def compute_error(self, state: ControlState) -> np.ndarray:
        return self.linear_inequality(state)[2]

    def compute_jacobian(self, state: ControlState) -> np.ndarray:
        return self.linear_inequality(state)[0]

    def is_converged(self, e: np.ndarray) -> bool:
        return bool(np.all(e <= 1e-4))  # inside the shrunk polygon, to a tenth of a millimetre

    def com_xy(self, state: ControlState) -> np.ndarray:
        """The CoM's projection in the first foot's frame (for the reports)."""
        return self.function.com_in_foot(_StateKinematics(state), False)[0][:2]

    def describe(self) -> dict:
        return {"name": self.name, "type": "com_in_support", "inequality": True, "margin": self.margin,
                "normals": self.function.normals.tolist(), "offsets": self.function.offsets.tolist(),
                "foot_frame": int(self.function.foot), "gain": self.gain.describe()}


def balance_levels(scene, data: pin.Data, q_init: np.ndarray) -> tuple[tuple[SystemTask, ...], tuple[SystemTask, ...]]:
    """The feet tasks (every standing robot's feet at their pose at ``q_init``: the plan's
    init, or where the segment starts) and the CoM
    tasks (their CoM in their support polygon shrunk by the margin) of a scene."""
    feet, coms = [], []
    pin.framesForwardKinematics(scene.model, data, q_init)
    for rname, b in scene.balance.items():
        for name, fid in zip(b.feet, b.foot_frames):
            feet.append(FootContactTask(f"foot:{name}", fid, data.oMf[fid].copy(), ConstantGain(10.0), tolerance=0.005))
        # scene.balance's offsets are the polygon shrunk by the problem's margin
        function = ComInPolygon(scene.model, b.root_joint, b.foot_frames[0], b.normals, b.offsets, name=f"com-in-support {rname}")
        coms.append(ComInSupportTask(f"com:{rname}", function, b.margin))
    return tuple(feet), tuple(coms)

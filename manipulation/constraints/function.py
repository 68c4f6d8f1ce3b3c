"""The abstract differentiable function f: C -> R^m of every numerical constraint."""

from __future__ import annotations

from abc import ABC, abstractmethod

import numpy as np
import pinocchio as pin

from .kinematics import Kinematics


class DifferentiableFunction(ABC):
    r"""A map :math:`f: \mathcal{C} \to \mathbb{R}^m` and its Jacobian.

    The Jacobian is taken with respect to the tangent space of the configuration space:

    .. math:: f(q \oplus \epsilon\, \delta) = f(q) + \epsilon\, J(q)\, \delta + o(\epsilon),
              \qquad q \oplus v = \mathrm{pin.integrate}(q, v),

    so it has ``model.nv`` columns. Subclasses implement :meth:`evaluate` on a
    :class:`Kinematics` already updated for ``q``; :meth:`value` and :meth:`jacobian` are
    conveniences that update a private workspace.
    """

    def __init__(self, model: pin.Model, name: str, output_size: int) -> None:
        self.model = model
        self.name = name
        self.output_size = int(output_size)
        self._kinematics: Kinematics | None = None

    @abstractmethod
    def evaluate(self, kin: Kinematics, jacobian: bool) -> tuple[np.ndarray, np.ndarray | None]:
        """``(f(q), J(q))`` for the ``q`` that ``kin`` was updated with; ``J`` is ``None``
        unless asked for (then ``kin`` must hold joint Jacobians)."""

    def depends_on_joints(self) -> frozenset[int]:
        """Joints the value may depend on (all of them unless a subclass knows better)."""
        return frozenset(range(1, self.model.njoints))

    def _own_kinematics(self) -> Kinematics:
        if self._kinematics is None:
            self._kinematics = Kinematics(self.model)
        return self._kinematics

    def value(self, q: np.ndarray) -> np.ndarray:
        kin = self._own_kinematics()
        kin.update(q, jacobians=False)
        return self.evaluate(kin, jacobian=False)[0]

    def jacobian(self, q: np.ndarray) -> np.ndarray:
        kin = self._own_kinematics()
        kin.update(q, jacobians=True)
        return self.evaluate(kin, jacobian=True)[1]

    def __repr__(self) -> str:
        return f"{type(self).__name__}({self.name!r}, output_size={self.output_size})"

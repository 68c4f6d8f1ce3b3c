"""The controller: measured joint state (and object poses) in, joint velocity command out."""

from __future__ import annotations

from collections.abc import Mapping
from dataclasses import dataclass

import numpy as np
import pinocchio as pin

from manipulation.control.measurement import MeasurementBlender
from manipulation.control.solvers import HierarchicalSolver, LevelEquation, QPCascade, SolverResult, make_solver
from manipulation.control.stack import TaskStack
from manipulation.control.state import ControlState, robot_velocity_count
from manipulation.control.tasks import PostureTask


@dataclass(frozen=True)
class ObjectSlot:
    """Where an object's free-flyer sits in the composite configuration."""

    name: str
    idx_q: int


@dataclass(frozen=True)
class ControlOutput:
    qdot: np.ndarray  # (nv_robot,) command
    errors: dict[str, np.ndarray]  # task name -> error
    converged: dict[str, bool]
    complete: bool  # every task within tolerance and the planned time elapsed
    solver: SolverResult


def joint_velocity(J: np.ndarray, v: np.ndarray) -> np.ndarray:
    """The joint velocity a posture task asks for: ``v`` itself for revolute and
    prismatic joints (J = I), else the least-squares solution of ``J qdot = v``."""
    if np.array_equal(J, np.eye(len(v))):
        return v
    return np.linalg.lstsq(J, v, rcond=None)[0]


def smoothstep(x: float) -> float:
    """:math:`3x^2 - 2x^3` on [0, 1]: zero slope at both ends."""
    x = min(max(x, 0.0), 1.0)
    return x * x * (3.0 - 2.0 * x)


class Controller:
    r"""Runs one task stack at a time.

    ``step(q, t, measured)`` builds the state (objects at their measured poses, blended
    with the modelled ones), asks every task for :math:`J_k \dot q = v_k`, solves the
    hierarchy under the joint bounds and returns :math:`\dot q_r`. The posture task's
    velocity is also the solver's damping reference: in the directions a nearly singular
    task cannot see, the robot moves as planned instead of stopping.

    Switching stacks at :math:`t_s` keeps the command continuous: the difference
    :math:`\delta = \dot q_{\mathrm{prev}} - \dot q_{\mathrm{new}}(t_s)` is added to the
    new command and faded out over ``switch_time`` with a smoothstep, then the sum is
    clipped to the bounds (continuous in q, so no jump is added).
    """

    def __init__(self, model: pin.Model, nv_robot: int, objects: tuple[ObjectSlot, ...] = (),
                 solver: HierarchicalSolver | None = None, switch_time: float = 0.05, measurement_blend_time: float = 0.1):
        self.model = model
        self.data = model.createData()
        self.nv = nv_robot
        self.objects = objects
        self.solver = solver if solver is not None else QPCascade()
        self.switch_time = switch_time
        self.blender = MeasurementBlender(measurement_blend_time)
        self.stack: TaskStack | None = None
        self._last_qdot: np.ndarray | None = None
        self._switch: tuple[float, np.ndarray | None] | None = None  # (t_s, delta once known)
        self._q_model: np.ndarray | None = None

    @classmethod
    def for_scene(cls, scene, solver: HierarchicalSolver | None = None, **kwargs) -> Controller:
        """A controller of the robots of a ``manipulation.scene.Scene``; the solver
        defaults to the problem's ``controller.solver`` (``hqp`` or ``pinv``)."""
        if solver is None:
            solver = make_solver(scene.problem.controller.solver)
        objects = tuple(ObjectSlot(o.name, o.idx_q) for o in sorted(scene.objects.values(), key=lambda o: o.idx_q))
        ctrl = cls(scene.model, robot_velocity_count(scene), objects, solver, **kwargs)
        ctrl._q_model = np.array(scene.q_init, dtype=float)
        return ctrl

    @property
    def nq_robot(self) -> int:
        return min((o.idx_q for o in self.objects), default=self.model.nq)

    def set_stack(self, stack: TaskStack, t: float) -> None:
        """Run ``stack`` from time ``t``; the command stays continuous across the switch."""
        if self.stack is not None and self._last_qdot is not None:
            self._switch = (t, None)
        self.stack = stack
        self.solver.reset()

    def reset(self) -> None:
        self.stack, self._last_qdot, self._switch = None, None, None
        self.blender.reset()
        self.solver.reset()

    def composite_configuration(self, q: np.ndarray, t: float, measured: Mapping[str, pin.SE3]) -> np.ndarray:
        """The composite q the tasks see: the robot part of ``q``; objects from ``q`` if it
        is composite, else from the stack's planned trajectory, then blended with the
        measured poses."""
        q = np.asarray(q, dtype=float)
        if len(q) == self.model.nq:
            full = q.copy()
        elif len(q) == self.nq_robot:
            planned = self.stack.model_configuration(t) if self.stack is not None else None
            base = planned if planned is not None else self._q_model
            full = np.array(base if base is not None else pin.neutral(self.model), dtype=float)
            full[: self.nq_robot] = q
        else:
            raise ValueError(f"q has {len(q)} values; give the robot joints ({self.nq_robot}) or the composite configuration ({self.model.nq})")
        slots = {o.name: o.idx_q for o in self.objects}
        unknown = set(measured) - set(slots)
        if unknown:
            raise ValueError(f"measured poses of unknown objects {sorted(unknown)} (objects: {sorted(slots)})")
        blended = self.blender.blend(slots, lambda obj: pin.XYZQUATToSE3(full[slots[obj]:slots[obj] + 7]), measured, t)
        for obj, M in blended.items():
            full[slots[obj]:slots[obj] + 7] = pin.SE3ToXYZQUAT(M)
        return full

    def step(self, q: np.ndarray, t: float, measured: Mapping[str, pin.SE3] | None = None) -> ControlOutput:
        if self.stack is None:
            raise RuntimeError("Controller.step called before set_stack")
        full = self.composite_configuration(q, t, measured or {})
        state = ControlState.compute(self.model, self.data, full, t, self.nv)
        lower, upper = self.stack.limits.bounds(state)
        equations, errors, reference = [], {}, None
        for level in self.stack.levels:
            Js, vs = [], []
            for task in level.tasks:
                J, v, e = task.linear_equation(state)
                w = np.sqrt(task.weight)
                Js.append(w * J)
                vs.append(w * v)
                errors[task.name] = e
                if isinstance(task, PostureTask):
                    reference = joint_velocity(J, v)
            if Js:
                inequality = all(getattr(task, "inequality", False) for task in level.tasks)
                equations.append(LevelEquation(level.name, np.vstack(Js), np.concatenate(vs), inequality))
        result = self.solver.solve(equations, lower, upper, reference)
        qdot = np.clip(self._blend_switch(result.qdot, t), lower, upper)
        self._last_qdot = qdot
        converged = self.stack.converged(errors)
        return ControlOutput(qdot, errors, converged, self.stack.is_complete(converged, t), result)

    def _blend_switch(self, qdot: np.ndarray, t: float) -> np.ndarray:
        if self._switch is None:
            return qdot
        t_s, delta = self._switch
        if delta is None:
            delta = self._last_qdot - qdot
            self._switch = (t_s, delta)
        fade = 1.0 - smoothstep((t - t_s) / self.switch_time) if self.switch_time > 0 else 0.0
        if fade <= 0.0:
            self._switch = None
            return qdot
        return qdot + fade * delta

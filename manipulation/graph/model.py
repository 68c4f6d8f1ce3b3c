"""The constraint graph as values: states, transitions and the graph that indexes them.

A **state** is a sub-manifold of the configuration space, the set of configurations that
satisfy its constraints (every grasp it names, the placement of every object not held).
A **transition** is a set of paths: every configuration of such a path satisfies the
constraints of the state the transition lies *in* (``containing``) and its ``leaf``
constraints, parameterizable ones whose right-hand side is read at the start of the path
(so the path stays in one leaf of the foliation they define).

A **waypoint transition** (HPP's ``WaypointEdge``) is a chain of sub-transitions through
waypoint states (pregrasp, intersec, preplace); a planner crosses it as a whole. Weights
are HPP's: 1 for grasp/release waypoint transitions, 10 for their level-set variants,
0 for loops, and :data:`SUB_TRANSITION` (-1, HPP's ``size_t(-1)``) for the
sub-transitions, never selected on their own.
"""

from __future__ import annotations

from collections.abc import Iterator
from dataclasses import dataclass, field
from typing import Literal

from manipulation.errors import ManipError
from manipulation.graph.symbols import Constraint, Grasp, Placement

SUB_TRANSITION = -1
WaypointKind = Literal["pregrasp", "intersec", "preplace"]


@dataclass(frozen=True)
class State:
    """A node of the graph. ``waypoint`` is None for a main state (a set of grasps);
    ``priority`` orders the states a configuration may belong to (most grasps first)."""

    name: str
    constraints: tuple[Constraint, ...]
    waypoint: WaypointKind | None = None
    priority: int = 0

    @property
    def is_waypoint(self) -> bool:
        return self.waypoint is not None

    @property
    def grasps(self) -> tuple[tuple[str, str], ...]:
        """(gripper, handle) pairs that hold in this state."""
        return tuple((c.gripper, c.handle) for c in self.constraints if isinstance(c, Grasp))

    @property
    def placed(self) -> tuple[str, ...]:
        """Objects lying on a support in this state."""
        return tuple(c.object for c in self.constraints if isinstance(c, Placement))


@dataclass(frozen=True)
class LevelSet:
    """What makes a transition a level-set one (HPP's ``LevelSetEdge``): the right-hand
    side of ``parameters`` is taken from a configuration of the roadmap that satisfies
    ``condition``, so that the path ends in a leaf of the target state the roadmap already
    reached (e.g. the same rotation of a sphere in the gripper, from a new placement)."""

    condition: tuple[Constraint, ...]
    parameters: tuple[Constraint, ...]


@dataclass(frozen=True)
class Transition:
    """An edge of the graph. ``path`` = constraints of the ``containing`` state + ``leaf``:
    everything a path along it satisfies. ``chain`` names the sub-transitions of a
    waypoint transition, in order. ``grasp`` is the (gripper, handle) that a grasp or
    release transition (or one of its sub-transitions) changes, ``direction`` which way."""

    name: str
    source: str
    target: str
    containing: str
    leaf: tuple[Constraint, ...]
    path: tuple[Constraint, ...]
    weight: int
    chain: tuple[str, ...] = ()
    short: bool = False
    level_set: LevelSet | None = None
    grasp: tuple[str, str] | None = None
    direction: Literal["grasp", "release"] | None = None

    @property
    def is_loop(self) -> bool:
        return self.source == self.target

    @property
    def is_waypoint_transition(self) -> bool:
        return bool(self.chain)

    @property
    def is_sub_transition(self) -> bool:
        return self.weight == SUB_TRANSITION


class UnknownName(ManipError):
    """A state or transition name that the graph does not have."""


@dataclass(frozen=True)
class ConstraintGraph:
    """States (main states first, in the compiler's order, then waypoint states) and
    transitions, with lookups by name. ``grippers``, ``handles`` and ``objects`` are the
    inventory the graph was compiled from, in the order names are abbreviated with."""

    states: tuple[State, ...]
    transitions: tuple[Transition, ...]
    grippers: tuple[str, ...]
    handles: tuple[str, ...]
    objects: tuple[str, ...]
    _states: dict[str, State] = field(init=False, repr=False, compare=False)
    _transitions: dict[str, Transition] = field(init=False, repr=False, compare=False)
    _out: dict[str, tuple[Transition, ...]] = field(init=False, repr=False, compare=False)

    def __post_init__(self) -> None:
        object.__setattr__(self, "_states", {s.name: s for s in self.states})
        object.__setattr__(self, "_transitions", {t.name: t for t in self.transitions})
        out: dict[str, list[Transition]] = {s.name: [] for s in self.states}
        for t in self.transitions:
            out[t.source].append(t)
        object.__setattr__(self, "_out", {k: tuple(v) for k, v in out.items()})

    def state(self, name: str) -> State:
        try:
            return self._states[name]
        except KeyError:
            raise UnknownName(_unknown("state", name, self._states)) from None

    def transition(self, name: str) -> Transition:
        try:
            return self._transitions[name]
        except KeyError:
            raise UnknownName(_unknown("transition", name, self._transitions)) from None

    def has_state(self, name: str) -> bool:
        return name in self._states

    def out_transitions(self, state: str, sub: bool = False) -> tuple[Transition, ...]:
        """Transitions leaving ``state``; sub-transitions only with ``sub``."""
        self.state(state)
        return tuple(t for t in self._out[state] if sub or not t.is_sub_transition)

    @property
    def main_states(self) -> tuple[State, ...]:
        return tuple(s for s in self.states if not s.is_waypoint)

    @property
    def waypoint_states(self) -> tuple[State, ...]:
        return tuple(s for s in self.states if s.is_waypoint)

    def waypoint_states_of(self, transition: str) -> tuple[str, ...]:
        """The waypoint states a waypoint transition passes through, in order."""
        return tuple(self.transition(t).target for t in self.transition(transition).chain[:-1])

    def state_with_grasps(self, grasps: frozenset[tuple[str, str]] | set[tuple[str, str]]) -> State | None:
        """The main state whose grasps are exactly ``grasps``, if the graph has one."""
        wanted = frozenset(grasps)
        return next((s for s in self.main_states if frozenset(s.grasps) == wanted), None)

    def constraints(self) -> Iterator[Constraint]:
        """Every distinct constraint of the graph, in order of first use."""
        seen: set[Constraint] = set()
        level_sets = [t.level_set.condition + t.level_set.parameters for t in self.transitions if t.level_set]
        for items in [s.constraints for s in self.states] + [t.path for t in self.transitions] + level_sets:
            for c in items:
                if c not in seen:
                    seen.add(c)
                    yield c


def _unknown(kind: str, name: str, known: dict) -> str:
    import difflib

    close = difflib.get_close_matches(name, list(known), n=1)
    hint = f" Did you mean '{close[0]}'?" if close else ""
    return f"the constraint graph has no {kind} '{name}'.{hint} Run `manip graph FILE` to list them."

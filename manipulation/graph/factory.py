"""The graph compiler: every admissible set of grasps becomes a state, every grasp that can
be added to a state a pair of waypoint transitions, as HPP's ``ConstraintGraphFactory``.

Let G be the grippers and H the handles (object by object, in the problem's order). A
main state is a partial injective map G -> H (each gripper holds at most one handle, each
handle is held by at most one gripper; an object held through two handles by two
grippers is a handover state). Its constraints are its grasps and the placement of every
object it does not hold; its *foliation* is the grasp complement of its symmetric handles
and the placement complement of the objects it does not hold.

States are visited depth first from the empty set of grasps, grippers in order, handles in
order, exactly as HPP's ``GraphFactoryAbstract._recurse``: so the states, transitions and
names come out in one order, stable from run to run. A state is admissible when

- every (gripper, handle) pair it holds is allowed by the rules (first matching rule
  decides, none: allowed);
- every object that cannot be placed is held. An object cannot be placed when it has no
  contact surface or the environment has none. HPP keeps such an object free, locked
  where it is (a ``LockedJoint`` complement, no placement): it could then be released
  in the air. We leave out the states where it is not held instead, because a released
  object falls in the simulation: it must be held from the initial configuration on.
  An object that is not movable (``movable: false``, a part on a fixture) is the
  exception: it keeps its pose in every state (:class:`Fixed` in every foliation, held
  or not), so a grasp of one of its handles is a contact of the tool, never a carry,
  and its grasps have no intersec or preplace waypoint.

Objects lie on the environment's contact surfaces and on the contact surfaces of the other
objects (a stack), as HPP's factory with those surfaces among its ``envContacts``:
an object's surface is a support unless its ``support`` flag is false or a placement
rule (``{object, support, allow: false}``) forbids it. The placement on an object's
surface is a relative placement of the two objects; its complement (which support,
where on it, the yaw) is the leaf's parameter, so a stacked object moves with its
support. Grippers carried by objects (``objects.<o>.grippers``) are grippers like the
robots': a state is also refused when an object's gripper would hold one of its own
handles, or objects hold each other in a cycle (nothing would carry them). When the
problem lists ``states``, only the sets of grasps matching one of them are states (HPP's
``Rule(grippers, handles, link=True)``, with which rules not matched are refused).

Adding grasp (g, h) of object o to state S gives state S' and, as HPP's
``makeTransition``, a forward ``g > h | S`` and a backward ``g < h | S'`` waypoint
transition through the waypoint states

=============  ================================================  ====================
waypoint       constraints                                       exists when
=============  ================================================  ====================
``_pregrasp``  placement(o) + pregrasp(g, h) + S without o        always
``_intersec``  placement(o) + grasp(g, h) + S                     o is placed in S
``_preplace``  preplacement(o) + grasp(g, h) + S without o        o is placed in S
=============  ================================================  ====================

so that a handover (o already held in S) goes through the pregrasp only. Sub-transitions
``_01, _12, ...`` (backward ``_43, _32, ...``) up to the first one that ends grasped lie
in S and keep S's foliation (the object stays where it lies); the others lie in S' and
keep its foliation (the object stays in the gripper); pregrasp -> intersec also keeps the
new grasp's complement. When both S and S' have a foliation, HPP adds level-set
transitions ``g > h | S_ls`` and, unless o is held in S, ``g < h | S'_ls`` (weight 10)
whose first (last) sub-transition takes the leaf of S' (S) from a configuration already
reached, so that the grasp leaves of a symmetric handle stay connected.
"""

from __future__ import annotations

import dataclasses
import re
from collections.abc import Sequence
from dataclasses import dataclass, field

from manipulation.errors import ProblemError
from manipulation.graph.model import SUB_TRANSITION, ConstraintGraph, LevelSet, State, Transition
from manipulation.graph.balance import balance_constraints
from manipulation.graph.symbols import (
    KIND_ORDER,
    Balance,
    Constraint,
    Fixed,
    Grasp,
    GraspComplement,
    Mask,
    Placement,
    PlacementComplement,
    PreGrasp,
    PrePlacement,
)
from manipulation.scene.builder import Scene
from manipulation.spec.models import PlacementRule, Rule, StatePattern

DEFAULT_MAX_STATES = 2000
WEIGHT_LOOP = 0
WEIGHT_WAYPOINT = 1
WEIGHT_LEVEL_SET = 10

Grasps = tuple[int | None, ...]  # per gripper, the index of the handle it holds


@dataclass(frozen=True)
class HandleInfo:
    name: str
    object: str
    mask: Mask
    clearance: float


@dataclass(frozen=True)
class Inventory:
    """What the compiler reads from a scene: names in the problem's order, the handles'
    masks and clearances, who has contact surfaces, the rules."""

    grippers: tuple[str, ...]
    gripper_clearance: tuple[float, ...]
    handles: tuple[HandleInfo, ...]
    objects: tuple[str, ...]
    object_surfaces: tuple[tuple[str, ...], ...]  # per object
    supports: tuple[str, ...]  # contact surfaces of the environment
    preplacement_distance: float
    rules: tuple[Rule | PlacementRule, ...] = ()
    supports_of: tuple[tuple[str, ...], ...] = ()  # per object, every surface it may lie on (default: ``supports``)
    gripper_objects: tuple[str | None, ...] = ()  # per gripper, the object that carries it (None: a robot)
    states: tuple[StatePattern, ...] | None = None  # the only admissible sets of grasps, when given
    fixed: tuple[str, ...] = ()  # objects that are not movable
    balance: tuple[Balance, ...] = ()  # common to every state (``graph/balance.py``)

    def object_supports(self, obj: int) -> tuple[str, ...]:
        return self.supports_of[obj] if self.supports_of else self.supports

    def placeable(self, obj: int) -> bool:
        return self.objects[obj] not in self.fixed and bool(self.object_surfaces[obj]) and bool(self.object_supports(obj))


def inventory(scene: Scene, rules: Sequence[Rule] | None = None) -> Inventory:
    """The compiler's input from a scene; ``rules`` default to the problem's."""
    rests = {f"{o}/{n}": c.rest for o, body in scene.problem.objects.items() for n, c in body.contact_surfaces.items()}
    surfaces = tuple(tuple(s.name for s in scene.surfaces.values() if s.on_object and s.owner == o and rests.get(s.name, True))
                     for o in scene.objects)
    all_rules = tuple(scene.problem.rules if rules is None else rules)
    return Inventory(
        grippers=tuple(scene.grippers),
        gripper_clearance=tuple(g.clearance for g in scene.grippers.values()),
        handles=tuple(HandleInfo(h.name, h.object, tuple(h.mask), h.clearance) for h in scene.handles.values()),  # type: ignore[arg-type]
        objects=tuple(scene.objects),
        object_surfaces=surfaces,
        supports=tuple(s.name for s in scene.surfaces.values() if not s.on_object),
        preplacement_distance=scene.problem.planner.preplacement_distance,
        rules=all_rules,
        supports_of=tuple(supports_of(scene, o, all_rules) for o in scene.objects),
        gripper_objects=tuple(g.robot if g.on_object else None for g in scene.grippers.values()),
        states=None if scene.problem.states is None else tuple(scene.problem.states),
        fixed=tuple(o for o in scene.objects if not scene.problem.objects[o].movable),
        balance=balance_constraints(scene),
    )


def support_allowed(rules: Sequence[Rule | PlacementRule], obj: str, surface: str) -> bool:
    """Whether the first placement rule matching (``obj``, ``surface``) allows it (none: allowed)."""
    for r in rules:
        if isinstance(r, PlacementRule) and re.fullmatch(r.object, obj) and re.fullmatch(r.support, surface):
            return r.allow
    return True


def supports_of(scene: Scene, obj: str, rules: Sequence[Rule | PlacementRule]) -> tuple[str, ...]:
    """The surfaces ``obj`` may lie on: the environment's, then the other objects' whose
    ``support`` flag is set, less those a placement rule forbids."""
    flags = {f"{o}/{n}": c.support for o, body in scene.problem.objects.items() for n, c in body.contact_surfaces.items()}
    env = [s.name for s in scene.surfaces.values() if not s.on_object]
    on_objects = [s.name for s in scene.surfaces.values() if s.on_object and s.owner != obj and flags.get(s.name, True)]
    return tuple(n for n in env + on_objects if support_allowed(rules, obj, n))


def pattern_table(pattern: StatePattern, grippers: Sequence[str], handles: Sequence[str]) -> tuple[tuple[bool, ...], ...]:
    """Per gripper, per what it holds (nothing, then each handle), whether ``pattern``
    admits it: a gripper a key matches holds a handle its value matches (nothing matches
    as the empty name), the others hold nothing. A set of grasps is the one the pattern
    describes when every gripper's entry admits it; the regular expressions run once per
    gripper and handle, not once per set of grasps the factory visits."""
    out = []
    for g in grippers:
        keys = [k for k in pattern if re.fullmatch(k, g)]
        if not keys:
            out.append((True,) + (False,) * len(handles))
        else:
            out.append(tuple(any(re.fullmatch(pattern[k], h) for k in keys) for h in ("", *handles)))
    return tuple(out)


def deciding_rule(rules: Sequence[Rule], gripper: str, handle: str) -> int | None:
    """Index of the first rule whose regular expressions both match in full, or None."""
    for i, r in enumerate(rules):
        if isinstance(r, Rule) and re.fullmatch(r.gripper, gripper) and re.fullmatch(r.handle, handle):
            return i
    return None


def grasp_allowed(rules: Sequence[Rule], gripper: str, handle: str) -> bool:
    i = deciding_rule(rules, gripper, handle)
    return True if i is None else rules[i].allow


class GraphTooLarge(ProblemError):
    """More main states than the compiler is allowed to build."""


@dataclass
class _Node:
    """A main state while compiling: its grasps, its manifold and its foliation."""

    grasps: Grasps
    state: State
    abbrev: str
    manifold: tuple[Constraint, ...]
    foliation: tuple[Constraint, ...]

    @property
    def name(self) -> str:
        return self.state.name


@dataclass
class _Compiler:
    inv: Inventory
    preplace_guide: bool
    max_states: int
    nodes: dict[Grasps, _Node] = field(default_factory=dict)
    explored: set[Grasps] = field(default_factory=set)
    waypoints: list[State] = field(default_factory=list)
    transitions: list[Transition] = field(default_factory=list)
    connected: set[tuple[str, str]] = field(default_factory=set)

    def __post_init__(self) -> None:
        inv = self.inv
        self.gripper_index = {g: i for i, g in enumerate(inv.grippers)}
        self.object_index = {o: i for i, o in enumerate(inv.objects)}
        self.object_of = tuple(self.object_index[h.object] for h in inv.handles)
        carriers = inv.gripper_objects or (None,) * len(inv.grippers)
        self.carrier = tuple(None if c is None else self.object_index[c] for c in carriers)
        # an object's gripper never holds the object's own handles
        self.pair_allowed = tuple(
            tuple(grasp_allowed(inv.rules, g, h.name) and self.carrier[ig] != self.object_of[ih]
                  for ih, h in enumerate(inv.handles)) for ig, g in enumerate(inv.grippers)
        )
        names = [h.name for h in inv.handles]
        self.patterns = None if inv.states is None else [pattern_table(p, inv.grippers, names) for p in inv.states]
        self._admissible: dict[Grasps, bool] = {}

    # ------------------------------------------------------------ constraints
    def grasp(self, ig: int, ih: int) -> Grasp:
        h = self.inv.handles[ih]
        return Grasp(self.inv.grippers[ig], h.name, h.mask)

    def grasp_complement(self, ig: int, ih: int) -> tuple[Constraint, ...]:
        h = self.inv.handles[ih]
        free: Mask = tuple(not m for m in h.mask)  # type: ignore[assignment]
        return (GraspComplement(self.inv.grippers[ig], h.name, free),) if any(free) else ()

    def pregrasp(self, ig: int, ih: int) -> PreGrasp:
        h = self.inv.handles[ih]
        return PreGrasp(self.inv.grippers[ig], h.name, h.mask, h.clearance + self.inv.gripper_clearance[ig])

    def placement(self, io: int) -> tuple[tuple[Constraint, ...], tuple[Constraint, ...], tuple[Constraint, ...]]:
        """(placement, complement, preplacement) of object ``io``; empty if it cannot be placed."""
        if not self.inv.placeable(io):
            return (), (), ()
        o, s, sup = self.inv.objects[io], self.inv.object_surfaces[io], self.inv.object_supports(io)
        return (Placement(o, s, sup),), (PlacementComplement(o, s, sup),), (PrePlacement(o, s, sup, self.inv.preplacement_distance),)

    def fixed(self) -> tuple[Fixed, ...]:
        """The pose of every object that is not movable, held in every state."""
        return tuple(Fixed(o) for o in self.inv.objects if o in self.inv.fixed)

    def order(self, c: Constraint) -> tuple[int, int]:
        if isinstance(c, Balance):
            return KIND_ORDER[Balance], self.inv.balance.index(c)
        if isinstance(c, (Grasp, PreGrasp, GraspComplement)):
            return KIND_ORDER[type(c)], self.gripper_index[c.gripper]
        return KIND_ORDER[type(c)], self.object_index[c.object]

    def union(self, *parts: Sequence[Constraint]) -> tuple[Constraint, ...]:
        return tuple(sorted({c for p in parts for c in p}, key=self.order))

    def minus(self, a: Sequence[Constraint], b: Sequence[Constraint]) -> tuple[Constraint, ...]:
        return tuple(c for c in a if c not in b)

    # ------------------------------------------------------------ states
    def held(self, grasps: Grasps, io: int) -> bool:
        return any(ih is not None and self.object_of[ih] == io for ih in grasps)

    def admissible(self, grasps: Grasps) -> bool:
        """Whether ``grasps`` is a state of the graph (asked for each set of grasps as
        often as the factory's recursion reaches it: answered once)."""
        if grasps not in self._admissible:
            self._admissible[grasps] = self._is_admissible(grasps)
        return self._admissible[grasps]

    def _is_admissible(self, grasps: Grasps) -> bool:
        pairs = all(ih is None or self.pair_allowed[ig][ih] for ig, ih in enumerate(grasps))
        placed_or_held = all(self.inv.placeable(io) or self.held(grasps, io) or self.inv.objects[io] in self.inv.fixed
                             for io in range(len(self.inv.objects)))
        return pairs and placed_or_held and self.carried(grasps) and self.listed(grasps)

    def carried(self, grasps: Grasps) -> bool:
        """No cycle of objects holding each other through their grippers (A holds B holds A)."""
        holder = {self.object_of[ih]: self.carrier[ig] for ig, ih in enumerate(grasps)
                  if ih is not None and self.carrier[ig] is not None}
        for start in holder:
            seen, o = set(), start
            while o in holder:
                if o in seen:
                    return False
                seen.add(o)
                o = holder[o]
        return True

    def listed(self, grasps: Grasps) -> bool:
        """Whether the grasps match one of the problem's ``states`` (always, when it has none)."""
        if self.patterns is None:
            return True
        return any(all(table[ig][0 if ih is None else ih + 1] for ig, ih in enumerate(grasps)) for table in self.patterns)

    def state_name(self, grasps: Grasps) -> str:
        parts = [f"{self.inv.grippers[ig]} grasps {self.inv.handles[ih].name}" for ig, ih in enumerate(grasps) if ih is not None]
        return " : ".join(parts) or "free"

    @staticmethod
    def abbrev(grasps: Grasps) -> str:
        return ":".join(f"{ig}-{ih}" for ig, ih in enumerate(grasps) if ih is not None) or "f"

    def node(self, grasps: Grasps) -> _Node:
        """The main state of ``grasps``, created with its loop on first use."""
        if grasps in self.nodes:
            return self.nodes[grasps]
        if len(self.nodes) >= self.max_states:
            raise GraphTooLarge(_too_large_message(self))
        manifold: list[Constraint] = list(self.inv.balance)
        foliation: list[Constraint] = []
        for ig, ih in enumerate(grasps):
            if ih is not None:
                manifold.append(self.grasp(ig, ih))
                foliation.extend(self.grasp_complement(ig, ih))
        for io in range(len(self.inv.objects)):
            if not self.held(grasps, io):
                pc, pcc, _ = self.placement(io)
                manifold.extend(pc)
                foliation.extend(pcc)
        foliation.extend(self.fixed())
        priority = sum(ih is not None for ih in grasps)
        state = State(self.state_name(grasps), self.union(manifold), None, priority)
        n = _Node(grasps, state, self.abbrev(grasps), state.constraints, self.union(foliation))
        self.nodes[grasps] = n
        self.transitions.append(Transition(
            f"Loop | {n.abbrev}", n.name, n.name, n.name, n.foliation, self.union(n.manifold, n.foliation), WEIGHT_LOOP))
        return n

    def recurse(self, grippers: tuple[int, ...], handles: tuple[int, ...], grasps: Grasps) -> None:
        current = self.node(grasps) if self.admissible(grasps) else None
        for ig in grippers:
            for ih in handles:
                if not self.pair_allowed[ig][ih]:
                    continue  # no admissible state holds this pair: nothing below to visit
                nxt_grasps = grasps[:ig] + (ih,) + grasps[ig + 1:]
                is_new = nxt_grasps not in self.explored
                self.explored.add(nxt_grasps)
                nxt = self.node(nxt_grasps) if self.admissible(nxt_grasps) else None
                if current is not None and nxt is not None:
                    self.connect(current, nxt, ig)
                if is_new:
                    self.recurse(tuple(g for g in grippers if g != ig), tuple(h for h in handles if h != ih), nxt_grasps)

    # ------------------------------------------------------------ transitions
    def connect(self, sf: _Node, st: _Node, ig: int) -> None:
        """The waypoint transitions between ``sf`` and ``st`` = ``sf`` + grasp by gripper ``ig``."""
        ih = st.grasps[ig]
        assert ih is not None
        g, h = self.inv.grippers[ig], self.inv.handles[ih].name
        forward, backward = f"{g} > {h} | {sf.abbrev}", f"{g} < {h} | {st.abbrev}"
        if (forward, backward) in self.connected:
            return
        self.connected.add((forward, backward))
        io = self.object_of[ih]
        no_place = self.held(sf.grasps, io)
        gc, gcc, pgc = (self.grasp(ig, ih),), self.grasp_complement(ig, ih), (self.pregrasp(ig, ih),)
        pc, pcc, ppc = ((), (), ()) if no_place else self.placement(io)
        rest = self.minus(sf.manifold, pc)

        chain: list[tuple[str, tuple[Constraint, ...]]] = [(sf.name, sf.manifold)]
        for kind, constraints, exists in (
            ("pregrasp", self.union(pc, pgc, rest), True),
            ("intersec", self.union(pc, gc, rest), bool(pc)),
            ("preplace", self.union(ppc, gc, rest), bool(ppc)),
        ):
            if exists:
                wp = State(f"{forward}_{kind}", constraints, kind)  # type: ignore[arg-type]
                self.waypoints.append(wp)
                chain.append((wp.name, wp.constraints))
        chain.append((st.name, st.manifold))
        n = len(chain) - 1
        in_target_from = 2  # HPP: sub-transitions from 1 + (pregrasp exists) on lie in st

        def sub(name: str, i: int, forward_way: bool, short: bool) -> Transition:
            inside, leaf = (sf.name, sf.foliation) if i < in_target_from else (st.name, st.foliation)
            if i == 1:
                leaf = self.union(leaf, gcc)
            if self.preplace_guide and pc and ppc and i == 2:
                leaf = self.union(leaf, pcc)
            (a, _), (b, _) = chain[i], chain[i + 1]
            src, dst = (a, b) if forward_way else (b, a)
            path = self.union(dict(chain)[inside], leaf)
            return Transition(name, src, dst, inside, leaf, path, SUB_TRANSITION, short=short, grasp=(g, h),
                              direction="grasp" if forward_way else "release")

        fwd = [sub(f"{forward}_{i}{i + 1}", i, True, i > 0) for i in range(n)]
        bwd = [sub(f"{backward}_{i + 1}{i}", i, False, i < n - 1) for i in range(n)]
        bwd.reverse()  # in the order a release crosses them: from st down to sf

        # the poses of fixed parts are in every foliation: alone they call for no level-set transition
        crossed = bool(self.minus(sf.foliation, self.fixed())) and bool(self.minus(st.foliation, self.fixed()))
        main = [
            self.waypoint_transition(forward, sf, st, sf.name, fwd, WEIGHT_WAYPOINT, (g, h), "grasp"),
            self.waypoint_transition(backward, st, sf, sf.name, bwd, WEIGHT_WAYPOINT, (g, h), "release"),
        ]
        level_sets: list[Transition] = []
        if crossed:
            first = fwd[0]
            ls_first = Transition(
                f"{first.name}_ls", first.source, first.target, sf.name, sf.foliation,
                self.union(sf.manifold, sf.foliation), SUB_TRANSITION,
                level_set=LevelSet(self.minus(st.manifold, sf.manifold), self.minus(st.foliation, sf.foliation)),
                grasp=(g, h), direction="grasp")
            level_sets.append(ls_first)
            main.append(self.waypoint_transition(
                f"{forward}_ls", sf, st, sf.name, [ls_first] + fwd[1:], WEIGHT_LEVEL_SET, (g, h), "grasp"))
            if not no_place:
                last = bwd[0]
                ls_last = Transition(
                    f"{last.name}_ls", last.source, last.target, st.name, st.foliation,
                    self.union(st.manifold, st.foliation), SUB_TRANSITION,
                    level_set=LevelSet(sf.manifold, self.minus(sf.foliation, st.foliation)),
                    grasp=(g, h), direction="release")
                level_sets.append(ls_last)
                main.append(self.waypoint_transition(
                    f"{backward}_ls", st, sf, sf.name, [ls_last] + bwd[1:], WEIGHT_LEVEL_SET, (g, h), "release"))
        self.transitions.extend(main + fwd + list(reversed(bwd)) + level_sets)

    @staticmethod
    def waypoint_transition(name: str, src: _Node, dst: _Node, inside: str, chain: list[Transition],
                            weight: int, grasp: tuple[str, str], direction: str) -> Transition:
        # as HPP's WaypointEdge, it carries no constraint itself: its sub-transitions do
        return Transition(name, src.name, dst.name, inside, (), (), weight, tuple(t.name for t in chain),
                          grasp=grasp, direction=direction)  # type: ignore[arg-type]

    def graph(self) -> ConstraintGraph:
        main = tuple(n.state for n in self.nodes.values())
        return ConstraintGraph(
            states=main + tuple(self.waypoints),
            transitions=tuple(self.transitions),
            grippers=self.inv.grippers,
            handles=tuple(h.name for h in self.inv.handles),
            objects=self.inv.objects,
        )


def compile_graph(
    source: Scene | Inventory,
    rules: Sequence[Rule] | None = None,
    preplace_guide: bool = False,
    max_states: int = DEFAULT_MAX_STATES,
) -> ConstraintGraph:
    """The constraint graph of a scene (or of an :class:`Inventory`).

    ``rules`` replace the problem's. ``preplace_guide`` also keeps the placement
    complement on intersec -> preplace (HPP's ``setPreplaceGuide``; hpp_benchmark's
    ur3-spheres sets it). Raises :class:`GraphTooLarge` past ``max_states`` main states.
    """
    inv = source if isinstance(source, Inventory) else inventory(source, rules)
    if rules is not None and isinstance(source, Inventory):
        inv = dataclasses.replace(inv, rules=tuple(rules))
    c = _Compiler(inv, preplace_guide, max_states)
    c.recurse(tuple(range(len(inv.grippers))), tuple(range(len(inv.handles))), (None,) * len(inv.grippers))
    return c.graph()


def pruning_rule(gripper: str, obj: str) -> str:
    """The YAML of a rule that forbids ``gripper`` every handle of ``obj``."""
    return f"{{gripper: '{re.escape(gripper)}', handle: '{re.escape(obj)}/.*', allow: false}}"


def grasp_counts(grippers: Sequence[str], objects: Sequence[str], states: Sequence[State]) -> dict[tuple[str, str], int]:
    """For each (gripper, object), how many of ``states`` have the gripper hold the object:
    the states a rule forbidding that pair would remove."""
    counts = {(g, o): 0 for g in grippers for o in objects}
    for s in states:
        for g, h in s.grasps:
            counts[(g, h.split("/", 1)[0])] += 1
    return counts


def _too_large_message(c: _Compiler) -> str:
    counts = grasp_counts(c.inv.grippers, c.inv.objects, [n.state for n in c.nodes.values()])
    (g, o), k = max(counts.items(), key=lambda kv: kv[1])
    return (f"the constraint graph has more than {c.max_states} main states ({len(c.inv.grippers)} grippers, "
            f"{len(c.inv.handles)} handles): planning on it would not end. Restrict which gripper may grasp "
            f"which handle with 'rules'; e.g. the rule {pruning_rule(g, o)} removes {k} of the first "
            f"{len(c.nodes)} states.")

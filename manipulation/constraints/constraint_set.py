"""A set of explicit and implicit constraints with their right-hand sides: the state or
leaf a configuration is projected on."""

from __future__ import annotations

from collections.abc import Iterable, Sequence
from dataclasses import dataclass

import numpy as np
import pinocchio as pin

from .explicit import Explicit
from .implicit import Comparison, Implicit
from .kinematics import Kinematics
from .solver import SolverResult, SolverSettings, solve


# module-level names for the calls of every Newton iteration (no attribute lookups)
_concatenate = np.concatenate
_less = np.less
_greater = np.greater


def _outside(x: np.ndarray, lo: np.ndarray, hi: np.ndarray) -> bool:
    """Whether an entry of ``x`` is below ``lo`` or above ``hi`` (the bytes of a boolean
    array searched for a one: a tenth of the cost of ``.any()``)."""
    return 1 in _less(x, lo).tobytes() or 1 in _greater(x, hi).tobytes()

_integrate = pin.integrate
_normalize = pin.normalize
_xyzquat_to_se3 = pin.XYZQUATToSE3


def _clampable_slots(model: pin.Model) -> tuple[np.ndarray, np.ndarray]:
    """(configuration slots with finite bounds that are plain coordinates, and for those
    that are also tangent columns, the pairs (q slot, v column))."""
    slots, pairs = [], []
    lo, hi = model.lowerPositionLimit, model.upperPositionLimit
    for j in model.joints[1:]:
        kind = j.shortname()
        if kind == "JointModelFreeFlyer":
            # one-to-one with the world-frame translation columns the solver uses
            cand, vector = range(j.idx_q, j.idx_q + 3), True
        elif kind == "JointModelPlanar":
            cand, vector = range(j.idx_q, j.idx_q + 2), False
        elif "Spherical" in kind or "UB" in kind or "Composite" in kind:
            cand, vector = (), False
        else:
            cand, vector = range(j.idx_q, j.idx_q + j.nq), j.nq == j.nv
        for k, i in enumerate(cand):
            if np.isfinite(lo[i]) and np.isfinite(hi[i]) and hi[i] - lo[i] < 1e300:
                slots.append(i)
                if vector:
                    pairs.append((i, j.idx_v + k))
    return np.array(slots, dtype=int), np.array(pairs, dtype=int).reshape(-1, 2)


def _revolute_slots(model: pin.Model) -> np.ndarray:
    """Configuration slots of bounded 1-dof revolute joints (an angle and the same angle
    plus 2 pi are one posture)."""
    out = []
    for j in model.joints[1:]:
        kind = j.shortname()
        if j.nq == 1 and (kind.startswith("JointModelR") and "UB" not in kind):
            out.append(j.idx_q)
    return np.array(out, dtype=int)


def _topological_order(explicit: Sequence[Explicit]) -> list[int] | None:
    """Indices of ``explicit`` so that each comes after those whose output it reads;
    ``None`` on a cycle."""
    out = {e.output_joint: i for i, e in enumerate(explicit)}
    deps = [{out[j] for j in e.input_joints if j in out} for e in explicit]
    order, done, visiting = [], set(), set()

    def visit(i: int) -> bool:
        if i in done:
            return True
        if i in visiting:
            return False
        visiting.add(i)
        if not all(visit(d) for d in deps[i]):
            return False
        visiting.discard(i)
        done.add(i)
        order.append(i)
        return True

    return order if all(visit(i) for i in range(len(explicit))) else None


@dataclass(frozen=True)
class _FreeFlyer:
    """A free-flyer solved by Newton, parameterized as R^3 x SO(3): world-frame
    translation velocity (so that a bound on x, y or z is a bound on one column, as for a
    revolute joint) and body angular velocity."""

    pose: slice  # its 7 configuration slots
    lin: slice  # its translation columns among the free columns
    v_lin: slice  # the same in the full tangent space


def _free_flyers(model: pin.Model, free: np.ndarray) -> tuple[_FreeFlyer, ...]:
    col = {c: k for k, c in enumerate(free)}
    out = []
    for j in model.joints[1:]:
        if j.shortname() == "JointModelFreeFlyer" and all(c in col for c in range(j.idx_v, j.idx_v + 6)):
            k = col[j.idx_v]  # the 6 columns stay contiguous among the free ones
            out.append(_FreeFlyer(slice(j.idx_q, j.idx_q + 7), slice(k, k + 3),
                                  slice(j.idx_v, j.idx_v + 3)))
    return tuple(out)


def _split_explicit(
    explicit: list[Explicit], implicit: list[Implicit], rhs_from_input: frozenset[str],
    solve_states: bool,
) -> tuple[list[Explicit], list[tuple[Explicit, tuple[Implicit, ...]]]]:
    """(explicit constraints solved by substitution, in the given order; the others with
    the implicit constraints that replace them)."""
    accepted: list[Explicit] = []
    converted: list[tuple[Explicit, tuple[Implicit, ...]]] = []
    read = frozenset().union(*(c.function.depends_on_joints() for c in implicit))
    for e in explicit:
        trial = accepted + [e]
        state = e.name in rhs_from_input
        if solve_states and state and e.parameterizable and not e.input_joints and e.output_joint in read:
            # a state whose object an implicit constraint also needs to move, while the
            # explicit form pins it in the world (a pregrasp of a placed object): let
            # Newton choose the leaf, e.g. slide the object towards the gripper. (An
            # object that follows free variables, as a grasped one, stays explicit.)
            converted.append((e, e.as_state_implicit()))
        elif any(a.output_joint == e.output_joint for a in accepted) or (
            _topological_order(trial) is None
        ):
            # with its rhs re-taken from the input, an implicit form keeping the parameter
            # rows would pin the object where the input has it: a state means any leaf,
            # so those rows are dropped
            converted.append((e, e.as_state_implicit() if state else e.as_implicit()))
        else:
            accepted = trial
    return accepted, converted


def _sliding(
    converted: list[tuple[Explicit, tuple[Implicit, ...]]], accepted: list[Explicit],
    rhs_from_input: frozenset[str], solve_states: bool,
) -> tuple[list[tuple[Explicit, tuple[Implicit, ...]]], list[tuple[Explicit, tuple[Implicit, ...]]]]:
    """(converted constraints of a state whose output Newton can slide from leaf to leaf
    along a constant basis instead of solving their state form, the other converted
    ones): a placed object that nothing else writes or reads."""
    written = {e.output_joint for e in accepted}
    read = frozenset().union(*(e.input_joints for e in accepted))
    sliding, rest = [], []
    for e, forms in converted:
        slides = (
            solve_states and e.name in rhs_from_input and e.parameterizable and not e.input_joints
            and e.output_joint not in written and e.output_joint not in read
            and e.sliding_basis(e.default_rhs()) is not None
        )
        (sliding if slides else rest).append((e, forms))
    return sliding, rest


def _seeded(
    converted: list[tuple[Explicit, tuple[Implicit, ...]]], accepted: list[Explicit],
    rhs_from_input: frozenset[str],
) -> tuple[Explicit, ...]:
    """The converted explicit constraints of a state that pin their output in the world
    (no input) and write a joint no substituted constraint writes: their explicit form,
    with the rhs of the leaf nearest to a configuration, is a start on the state."""
    written = {e.output_joint for e in accepted}
    return tuple(
        e for e, _ in converted
        if e.name in rhs_from_input and e.parameterizable and not e.input_joints
        and e.output_joint not in written
    )


def _slots(index: np.ndarray) -> slice:
    """The contiguous indices of one joint as a slice (cheaper to index with)."""
    return slice(int(index[0]), int(index[-1]) + 1)


def _selection(n: int, columns: np.ndarray) -> np.ndarray:
    """The n x len(columns) matrix whose column k is the unit vector of ``columns[k]``."""
    out = np.zeros((n, len(columns)))
    out[columns, np.arange(len(columns))] = 1.0
    return out


def _reads_outputs(
    levels: tuple[tuple[int, ...], ...], implicit: tuple[Implicit, ...], explicit: Sequence[Explicit]
) -> tuple[bool, ...]:
    """Per level, whether one of its constraints depends on an output of ``explicit``."""
    outputs = frozenset(e.output_joint for e in explicit)
    return tuple(
        any(not outputs.isdisjoint(implicit[i].function.depends_on_joints()) for i in level)
        for level in levels
    )


def _inequality_rows(levels: tuple[tuple[int, ...], ...], implicit: tuple[Implicit, ...]) -> list[np.ndarray]:
    """Per level, which of its stacked rows are compared with an inequality."""
    return [np.array([cmp in (Comparison.SUPERIOR, Comparison.INFERIOR)
                      for i in level for cmp in implicit[i].comparison]) for level in levels]


@dataclass(frozen=True)
class _Structure:
    """What copies of a set share: the constraints, their solving order, the free columns."""

    model: pin.Model
    explicit: tuple[Explicit, ...]  # solved by substitution, in dependency order
    chained: tuple[Explicit, ...]  # those whose output moves with the free variables
    explicit_q: tuple[slice, ...]  # configuration slots of each explicit output
    chained_q: tuple[slice, ...]
    chained_v: tuple[slice, ...]  # tangent columns of each chained output
    chain_identity: np.ndarray  # nv x n_free, one on the free columns: T's start
    level_reads_chained: tuple[bool, ...]  # whether a level reads a chained output
    outputs_unread: bool  # no implicit constraint reads an explicit output
    implicit: tuple[Implicit, ...]  # including the implicit forms of rejected explicits
    converted: tuple[tuple[Explicit, tuple[Implicit, ...]], ...]
    levels: tuple[tuple[int, ...], ...]  # indices into implicit, by priority
    free: np.ndarray  # tangent columns solved by Newton
    free_slice: slice | None  # the free columns as a slice when contiguous (not all)
    level_inequality_rows: tuple[np.ndarray, ...]  # rows compared with an inequality
    level_has_inequality: tuple[bool, ...]
    free_flyers: tuple[_FreeFlyer, ...]
    seeded: tuple[Explicit, ...]  # state forms whose explicit form seeds the start
    sliding: tuple[Explicit, ...]  # outputs moved by Newton along their sliding basis
    sliding_forms: tuple[Implicit, ...]  # their state forms (residual, errors)
    n_sliding_implicit: int  # the last implicit constraints: what sliding does not keep
    sliding_cols: tuple[slice, ...]  # their solver variables, after the free columns
    sliding_v: tuple[slice, ...]  # their output's tangent columns
    n_solver: int  # free columns + sliding variables
    has_quaternions: bool
    all_free: bool
    settings: SolverSettings
    rhs_from_input: frozenset[str]
    clamp_slots: np.ndarray
    clamp_lo: np.ndarray
    clamp_hi: np.ndarray
    vector_pairs: np.ndarray  # (q slot, free column index) of bounded vector coordinates
    vector_lo: np.ndarray
    vector_hi: np.ndarray
    revolute: np.ndarray  # bounded 1-dof revolute slots, wrapped by 2 pi at the start
    revolute_lo: np.ndarray
    revolute_hi: np.ndarray


class ConstraintSet:
    r"""Explicit and implicit constraints with right-hand sides, and the projector on them.

    Explicit constraints are accepted in the given order as long as their output joint is
    not already an output and they close no dependency cycle; the others are replaced by
    their implicit forms (as HPP's solver by substitution does). Newton iterations run on
    the free columns only, the implicit Jacobians composed with the explicit ones
    (:math:`J = J_h T`, :math:`T = \partial q / \partial q_{free}` by the chain rule).

    The right-hand sides (one vector per constraint name) make a leaf: ``set_rhs_from(q)``
    takes every parameterizable one from ``q`` ("the leaf through q"); ``copy`` and
    ``with_rhs_from`` share everything but the rhs, so a leaf per tree node is cheap.
    The names in ``rhs_from_input`` are re-taken from the configuration being projected at
    the start of each ``project``: a state (union of leaves) rather than a leaf. With
    ``solve_states`` such a parameterizable explicit constraint that pins its output in
    the world (no input joints: a placement on a fixed surface) while an implicit
    constraint of the set reads that output lets Newton pick the leaf (on ur3-spheres,
    pregrasp-state success 32 % -> 62 %); without, the leaf is the input's. Its output
    starts on the leaf nearest to the input; then, when the constraint has a sliding
    basis and nothing else writes or reads its output (``sliding``: an object placed on a
    fixed support), Newton moves it along that basis, 3 variables that keep the plane and
    the normals exactly, with only ``Explicit.sliding_implicit`` (the contact centre over
    its polygon, 2 rows, zero and constant almost everywhere) among the implicit
    constraints; otherwise it solves the state form (implicit, parameter rows dropped,
    see ``Explicit.as_state_implicit``).
    One pinocchio ``Data`` per set, shared by its copies: use ``copy(own_workspace=True)``
    for another thread.
    """

    def __init__(
        self,
        model: pin.Model,
        implicit: Iterable[Implicit] = (),
        explicit: Iterable[Explicit] = (),
        settings: SolverSettings = SolverSettings(),
        rhs_from_input: Iterable[str] = (),
        name: str = "",
        solve_states: bool = True,
    ) -> None:
        implicit, explicit = list(implicit), list(explicit)
        rhs_from_input = frozenset(rhs_from_input)
        names = [c.name for c in implicit] + [e.name for e in explicit]
        dup = {n for n in names if names.count(n) > 1}
        if dup:
            raise ValueError(f"constraint names must be unique in a set: {sorted(dup)}")
        accepted, converted = _split_explicit(explicit, implicit, rhs_from_input, solve_states)
        order = _topological_order(accepted)
        accepted = [accepted[i] for i in order]
        sliding, converted = _sliding(converted, accepted, rhs_from_input, solve_states)
        inside = tuple(c for e, _ in sliding for c in e.sliding_implicit())
        all_implicit = tuple(implicit) + tuple(c for _, cs in converted for c in cs) + inside
        priorities = sorted({c.priority for c in all_implicit})
        levels = tuple(
            tuple(i for i, c in enumerate(all_implicit) if c.priority == p) for p in priorities
        )
        written = accepted + [e for e, _ in sliding]
        out_cols = np.concatenate([e.out_v for e in written]) if written else np.array([], int)
        free = np.setdiff1d(np.arange(model.nv), out_cols)
        sliding_cols, n_solver = [], len(free)
        for e, _ in sliding:
            width = e.sliding_basis(e.default_rhs()).shape[1]
            sliding_cols.append(slice(n_solver, n_solver + width))
            n_solver += width
        slots, pairs = _clampable_slots(model)
        # explicit outputs are written after clamping: their bounds are their own business
        if accepted:
            slots = np.setdiff1d(slots, np.concatenate([e.out_q for e in accepted]))
        col_index = {c: k for k, c in enumerate(free)}
        vector_pairs = np.array(
            [(qi, col_index[vi]) for qi, vi in pairs if vi in col_index], dtype=int
        ).reshape(-1, 2)
        unknown = set(rhs_from_input) - {e.name for e in explicit} - {c.name for c in implicit}
        if unknown:
            raise ValueError(f"rhs_from_input names no constraint of the set: {sorted(unknown)}")
        level_ineq = _inequality_rows(levels, all_implicit)
        contiguous = len(free) > 0 and free[-1] - free[0] + 1 == len(free)
        self._s = _Structure(
            model=model,
            explicit=tuple(accepted),
            chained=tuple(x for x in accepted if x.input_joints),
            explicit_q=tuple(_slots(e.out_q) for e in accepted),
            chained_q=tuple(_slots(e.out_q) for e in accepted if e.input_joints),
            chained_v=tuple(_slots(e.out_v) for e in accepted if e.input_joints),
            chain_identity=_selection(model.nv, free),
            level_reads_chained=_reads_outputs(levels, all_implicit, [e for e in accepted if e.input_joints]),
            outputs_unread=not any(_reads_outputs((tuple(range(len(all_implicit))),), all_implicit, accepted)),
            implicit=all_implicit,
            converted=tuple(converted),
            levels=levels,
            free=free,
            free_slice=(slice(int(free[0]), int(free[-1]) + 1)
                        if contiguous and len(free) < model.nv else None),
            level_inequality_rows=tuple(level_ineq),
            level_has_inequality=tuple(bool(r.any()) for r in level_ineq),
            free_flyers=_free_flyers(model, free),
            seeded=tuple(e for e, _ in sliding) + _seeded(converted, accepted, rhs_from_input),
            sliding=tuple(e for e, _ in sliding),
            sliding_forms=tuple(c for _, cs in sliding for c in cs),
            n_sliding_implicit=len(inside),
            sliding_cols=tuple(sliding_cols),
            sliding_v=tuple(slice(int(e.out_v[0]), int(e.out_v[-1]) + 1) for e, _ in sliding),
            n_solver=n_solver,
            has_quaternions=any(j.nq != j.nv for j in model.joints[1:]),
            all_free=len(free) == model.nv,
            settings=settings,
            rhs_from_input=rhs_from_input,
            clamp_slots=slots,
            clamp_lo=model.lowerPositionLimit[slots].copy(),
            clamp_hi=model.upperPositionLimit[slots].copy(),
            vector_pairs=vector_pairs,
            vector_lo=model.lowerPositionLimit[vector_pairs[:, 0]].copy(),
            revolute=(rev := _revolute_slots(model)),
            revolute_lo=model.lowerPositionLimit[rev].copy(),
            revolute_hi=model.upperPositionLimit[rev].copy(),
            vector_hi=model.upperPositionLimit[vector_pairs[:, 0]].copy(),
        )
        self.name = name
        self._clamped = False
        self._wrap = True
        self._kinematics_of: tuple[np.ndarray, bytes] | None = None
        self._kin = Kinematics(model)
        self._basis = [e.sliding_basis(e.default_rhs()) for e in self._s.sliding]
        self._rhs_source: np.ndarray | None = None
        self._rhs: dict[str, np.ndarray] = {c.name: c.default_rhs() for c in implicit}
        self._rhs.update({e.name: e.default_rhs() for e in explicit})
        self._implicit_rhs: list[np.ndarray] = []
        self._refresh_implicit_rhs()

    # -- description --------------------------------------------------------------------
    @property
    def model(self) -> pin.Model:
        return self._s.model

    @property
    def settings(self) -> SolverSettings:
        return self._s.settings

    @property
    def explicit(self) -> tuple[Explicit, ...]:
        """The explicit constraints solved by substitution, in solving order."""
        return self._s.explicit

    @property
    def implicit(self) -> tuple[Implicit, ...]:
        """The implicit constraints, including the implicit forms of rejected explicits."""
        return self._s.implicit

    @property
    def converted(self) -> tuple[Explicit, ...]:
        """Explicit constraints that are solved through their implicit forms."""
        return tuple(e for e, _ in self._s.converted)

    @property
    def sliding(self) -> tuple[Explicit, ...]:
        """Explicit constraints of a state whose output Newton moves from leaf to leaf
        along their sliding basis (a placed object the gripper approaches slides on its
        support), their state form kept satisfied by construction."""
        return self._s.sliding

    @property
    def free_columns(self) -> np.ndarray:
        """Tangent columns solved by Newton (the sliding outputs' excepted)."""
        return self._s.free

    @property
    def names(self) -> tuple[str, ...]:
        return tuple(self._rhs)

    # -- right-hand sides ---------------------------------------------------------------
    def copy(self, own_workspace: bool = False) -> ConstraintSet:
        """A set sharing the constraints (and, unless ``own_workspace``, the pinocchio
        ``Data``: copies must then be used from one thread) with its own rhs. With
        ``own_workspace`` the copy may run in another thread (the constraints' own
        ``value``/``jacobian`` conveniences excepted)."""
        other = object.__new__(ConstraintSet)
        other._s = self._s
        other.name = self.name
        other._kin = Kinematics(self._s.model) if own_workspace else self._kin
        other._basis = list(self._basis)
        other._rhs_source = None
        other._kinematics_of = None
        other._clamped = False
        other._wrap = True
        other._rhs = {k: v.copy() for k, v in self._rhs.items()}
        other._implicit_rhs = [r.copy() for r in self._implicit_rhs]
        return other

    def rhs(self, name: str) -> np.ndarray:
        return self._rhs[name].copy()

    def rhs_vector(self) -> np.ndarray:
        """All rhs concatenated in ``names`` order (to compare or hash leaves)."""
        return np.concatenate([self._rhs[n] for n in self._rhs]) if self._rhs else np.zeros(0)

    def set_rhs(self, name: str, rhs: np.ndarray) -> None:
        c = self._constraint(name)
        self._rhs[name] = c.checked_rhs(rhs)
        self._refresh_implicit_rhs()

    def set_rhs_from(self, q: np.ndarray, names: Iterable[str] | None = None) -> None:
        """Take the rhs of every parameterizable constraint (or of ``names``) from ``q``."""
        kin = self._kin
        kin.update(np.asarray(q, dtype=float), jacobians=False)
        self._take_rhs(kin, names)
        self._refresh_implicit_rhs()

    def with_rhs_from(self, q: np.ndarray, names: Iterable[str] | None = None) -> ConstraintSet:
        """A copy on the leaf through ``q``."""
        other = self.copy()
        other.set_rhs_from(q, names)
        return other

    def _constraint(self, name: str) -> Implicit | Explicit:
        for c in self._s.implicit[: self._n_own_implicit()]:
            if c.name == name:
                return c
        for e in self._s.explicit + self.converted + self._s.sliding:
            if e.name == name:
                return e
        raise KeyError(f"no constraint named {name!r} in the set")

    def _take_rhs(self, kin: Kinematics, names: Iterable[str] | None) -> None:
        wanted = None if names is None else set(names)
        for c in self._s.implicit[: self._n_own_implicit()]:
            if (wanted is None and c.parameterizable) or (wanted is not None and c.name in wanted):
                value = c.function.evaluate(kin, jacobian=False)[0]
                self._rhs[c.name] = c.rhs_from_value(value, self._rhs[c.name])
        for e in self._s.explicit + self.converted + self._s.sliding:
            if (wanted is None and e.parameterizable) or (wanted is not None and e.name in wanted):
                self._rhs[e.name] = e.rhs_from(kin)

    def _n_own_implicit(self) -> int:
        s = self._s
        return len(s.implicit) - sum(len(cs) for _, cs in s.converted) - s.n_sliding_implicit

    def _refresh_implicit_rhs(self) -> None:
        own = self._n_own_implicit()
        rhs = [self._rhs[c.name] for c in self._s.implicit[:own]]
        for e, _ in self._s.converted:
            if e.name in self._s.rhs_from_input:
                rhs.extend(e.state_implicit_rhs(self._rhs[e.name]))
            else:
                rhs.extend(e.implicit_rhs(self._rhs[e.name]))
        rhs.extend(c.default_rhs() for c in self._s.implicit[len(rhs):])
        self._implicit_rhs = rhs

    # -- evaluation ---------------------------------------------------------------------
    def apply_explicit(self, q: np.ndarray) -> np.ndarray:
        """``q`` with every explicit output substituted (a copy)."""
        q = np.array(q, dtype=float)
        self._substitute(q)
        return q

    def _substitute(self, q: np.ndarray, constant: bool = True) -> None:
        """Write every explicit output into ``q``; with ``constant`` false only those with
        inputs (a Newton step moves no other output: their columns are not solved)."""
        kin, stale, s = self._kin, True, self._s
        written: set[int] = set()
        for e, slots in (zip(s.explicit, s.explicit_q) if constant else zip(s.chained, s.chained_q)):
            if e.input_joints and (stale or not written.isdisjoint(e.input_joints)):
                kin.update(q, jacobians=False)
                stale, written = False, set()
            q[slots] = e.output_configuration(kin, self._rhs[e.name])
            written.add(e.output_joint)
        # the forward kinematics is that of q but for the outputs written since, which no
        # implicit constraint reads: levels(q) can start from it
        self._kinematics_of = (q, q.tobytes()) if s.outputs_unread and not stale else None

    def levels(self, q: np.ndarray, jacobian: bool) -> list[tuple[np.ndarray, np.ndarray | None]]:
        """Per priority level, the error and its Jacobian on the free columns at ``q``
        (explicit constraints assumed applied)."""
        if not self._s.levels:
            return []
        kin, known = self._kin, self._kinematics_of
        if known is not None and known[0] is q and kin.q is q and known[1] == q.tobytes():
            # the forward kinematics of the substitution (q unchanged since)
            if jacobian:
                kin.add_jacobians()
        else:
            kin.update(q, jacobians=jacobian)
        self._kinematics_of = None
        return self._evaluate(q, jacobian, None)

    def jacobians(
        self, q: np.ndarray, levels: list[tuple[np.ndarray, np.ndarray | None]]
    ) -> list[tuple[np.ndarray, np.ndarray]]:
        """``levels`` (the errors ``levels(q, jacobian=False)`` just gave) with their
        Jacobians: the joint Jacobians from the forward kinematics already done, the same
        as ``levels(q, jacobian=True)`` bit for bit."""
        kin = self._kin
        if not levels or levels[0][1] is not None:
            return levels
        if kin.q is not q:  # another configuration was evaluated since
            return self.levels(q, jacobian=True)
        kin.add_jacobians()
        return self._evaluate(q, True, [e for e, _ in levels])

    def _evaluate(
        self, q: np.ndarray, jacobian: bool, errors: list[np.ndarray] | None
    ) -> list[tuple[np.ndarray, np.ndarray | None]]:
        """:meth:`levels` on the updated kinematics; ``errors``: the levels' errors, known
        already (then only the Jacobians are used)."""
        s, kin = self._s, self._kin
        T = None
        rhs = self._implicit_rhs
        out = []
        for k, level in enumerate(s.levels):
            if len(level) == 1:
                c = s.implicit[level[0]]
                value, J = c.function.evaluate(kin, jacobian)
                e = c.error(value, rhs[level[0]]) if errors is None else errors[k]
            else:
                # stacked by np.concatenate (np.vstack's Python wrapper costs ~5 us)
                es, Js = [], []
                for i in level:
                    c = s.implicit[i]
                    value, Ji = c.function.evaluate(kin, jacobian)
                    if errors is None:
                        es.append(c.error(value, rhs[i]))
                    Js.append(Ji)
                e = _concatenate(es) if errors is None else errors[k]
                J = _concatenate(Js) if jacobian else None
            if not jacobian:
                out.append((e, None))
                continue
            if s.level_has_inequality[k]:
                # a satisfied inequality row (error 0) does not constrain the step
                J = np.where(((e == 0.0) & s.level_inequality_rows[k])[:, None], 0.0, J)
            J_full = J
            if s.level_reads_chained[k]:
                if T is None:
                    T = self._explicit_chain(kin)
                J = J.dot(T)  # @'s BLAS call without the gufunc's overhead
            elif s.free_slice is not None:
                # no chained output among the level's inputs: its columns of J are zero,
                # J T is J on the free columns (exactly)
                J = J[:, s.free_slice]
            elif not s.all_free:
                J = J[:, s.free]
            if s.free_flyers:
                J = self._solver_basis(J, q)
            if s.sliding:
                J = np.concatenate(
                    [J] + [J_full[:, v] @ S for v, S in zip(s.sliding_v, self._basis)], axis=1
                )
            out.append((e, J))
        return out

    def _solver_basis(self, J: np.ndarray, q: np.ndarray) -> np.ndarray:
        r"""``J`` (a fresh array) with free-flyer translation columns in the world frame:
        the body velocity is :math:`v = R^T \dot p`, so :math:`J_p = J_v R^T`."""
        for ff in self._s.free_flyers:
            R = _xyzquat_to_se3(q[ff.pose]).rotation
            J[:, ff.lin] = J[:, ff.lin].dot(R.T)
        return J

    def _explicit_chain(self, kin: Kinematics) -> np.ndarray:
        r""":math:`T = \partial q / \partial q_{free}` (nv x n_free): identity on the free
        columns, :math:`\partial g_k/\partial q\; T` on the outputs, in solving order."""
        s = self._s
        T = s.chain_identity.copy()
        for e, cols in zip(s.chained, s.chained_v):
            T[cols] = e.output_jacobian(kin, self._rhs[e.name]).dot(T)
        return T

    def residual(self, q: np.ndarray) -> float:
        """Norm of the stacked error at ``q`` as it is: the implicit errors (a sliding
        constraint's by its state form) and, for the explicit constraints, ``q`` minus its
        substituted version."""
        q = np.asarray(q, dtype=float)
        d = pin.difference(self._s.model, q, self.apply_explicit(q))
        total = float(d.dot(d))
        if self._s.sliding:
            errors = self.errors(q)
            for c in self._s.implicit[len(self._s.implicit) - self._s.n_sliding_implicit:]:
                errors.pop(c.name)
            total += sum(float(e.dot(e)) for e in errors.values())
        else:
            total += sum(float(e.dot(e)) for e, _ in self.levels(q, jacobian=False))
        return float(np.sqrt(total))

    def _sliding_errors(self, q: np.ndarray) -> dict[str, np.ndarray]:
        """Errors of the sliding constraints' state forms (equal to zero) at ``q``."""
        if not self._s.sliding_forms:
            return {}
        kin = self._kin
        kin.update(np.asarray(q, dtype=float), jacobians=False)
        return {c.name: c.error(c.function.evaluate(kin, False)[0], np.zeros(c.size))
                for c in self._s.sliding_forms}

    def is_satisfied(self, q: np.ndarray, threshold: float | None = None) -> bool:
        t = self._s.settings.error_threshold if threshold is None else threshold
        return self.residual(q) <= t

    def errors(self, q: np.ndarray) -> dict[str, np.ndarray]:
        """Error of each implicit constraint at ``q`` (for diagnostics)."""
        kin = self._kin
        kin.update(np.asarray(q, dtype=float), jacobians=False)
        out = {
            c.name: c.error(c.function.evaluate(kin, False)[0], self._implicit_rhs[i])
            for i, c in enumerate(self._s.implicit)
        }
        out.update(self._sliding_errors(q))
        return out

    # -- projection ---------------------------------------------------------------------
    def project(
        self, q: np.ndarray, settings: SolverSettings | None = None, wrap_angles: bool = True,
        with_levels: bool = False,
    ) -> SolverResult:
        """Newton projection of ``q`` on the set (see :mod:`.solver`). Never raises on an
        infeasible set: ``success`` is false and ``residual`` says by how much.

        ``q`` is first brought into the bounds: with ``wrap_angles`` a revolute angle out
        of its bounds is turned by multiples of 2 pi when that lands inside them (a random
        sample: the same posture), then every bounded coordinate is clamped. A path
        projector passes ``wrap_angles=False``: its guesses are next to the previous
        sample and must not jump by a turn, and ``with_levels=True``: it moves on from the
        result along the tangent space (see ``SolverResult.levels``)."""
        if self._s.rhs_from_input:
            self.set_rhs_from(q, self._s.rhs_from_input)
            self._rhs_source = q  # the seeds' nearest leaves are these rhs
        self._wrap = wrap_angles
        try:
            return solve(self, q, self._s.n_solver, settings or self._s.settings, with_levels)
        finally:
            self._rhs_source = None

    # NewtonProblem protocol
    def _clamp(self, q: np.ndarray) -> None:
        s = self._s
        x = q[s.clamp_slots]
        self._clamped = _outside(x, s.clamp_lo, s.clamp_hi)
        if self._clamped:
            # np.clip costs ~7 us on these sizes; most steps stay inside the bounds
            q[s.clamp_slots] = np.minimum(np.maximum(x, s.clamp_lo), s.clamp_hi)

    def start(self, q: np.ndarray) -> np.ndarray:
        taken = q is self._rhs_source
        s = self._s
        if s.has_quaternions:
            # a sample's quaternions need not be unit (normalize returns a copy)
            q = _normalize(s.model, np.asarray(q, dtype=float))
        else:
            q = np.array(q, dtype=float)
        if self._wrap and len(s.revolute):
            # an angle outside the bounds is brought back by turns of 2 pi when that lands
            # inside them (the same posture) before any clamping
            x, lo, hi = q[s.revolute], s.revolute_lo, s.revolute_hi
            if _outside(x, lo, hi):
                turns = np.ceil((lo - x) / (2 * np.pi))
                y = x + 2 * np.pi * turns
                q[s.revolute] = np.where((x < lo) | (x > hi), np.where(y <= hi, y, x), x)
        self._clamp(q)
        if self._s.seeded:
            self._seed(q, taken)
        self._substitute(q)
        return q

    def _seed(self, q: np.ndarray, taken: bool) -> None:
        """Put the output of each explicit constraint solved in its state form (or slid)
        on the leaf nearest to ``q`` (a placed object dropped on its support): the Newton
        iterations then start with those rows satisfied and only slide it within the
        state. ``taken``: the rhs were just taken from ``q`` (by ``project``)."""
        kin = self._kin
        if not taken:
            kin.update(q, jacobians=False)
        for e in self._s.seeded:
            rhs = self._rhs[e.name] if taken else e.rhs_from(kin)
            q[e.out_q] = e.output_configuration(kin, rhs)
        for i, e in enumerate(self._s.sliding):
            self._basis[i] = e.sliding_basis(self._rhs[e.name] if taken else e.rhs_from(kin))

    def step(self, q: np.ndarray, delta: np.ndarray, explicit: bool = True) -> np.ndarray:
        """``q (+) delta`` on the solver's coordinates, clamped to the bounds, and with
        ``explicit`` the explicit outputs that move with it substituted (a guess that
        ``project`` starts from next needs not: ``start`` substitutes every output)."""
        s = self._s
        v = np.zeros(s.model.nv)
        if s.sliding:
            for e, S, cols in zip(s.sliding, self._basis, s.sliding_cols):
                v[e.out_v] = S @ delta[cols]
            delta = delta[: len(s.free)]
        if s.free_slice is not None:
            v[s.free_slice] = delta
        else:
            v[s.free] = delta
        for ff in s.free_flyers:
            # world translation step -> body velocity; pinocchio's exp6 then moves the
            # translation by dp up to second order, which Newton does not mind
            v[ff.v_lin] = _xyzquat_to_se3(q[ff.pose]).rotation.T.dot(v[ff.v_lin])
        q = _integrate(s.model, q, v)
        self._clamp(q)
        if explicit:
            self._substitute(q, constant=False)
        return q

    def free_tangent(self, q: np.ndarray, v: np.ndarray) -> np.ndarray:
        """A full tangent vector ``v`` at ``q`` (pinocchio's basis) as the solver's free
        coordinates (world-frame free-flyer translations), the inverse of ``step`` to
        first order."""
        s = self._s
        if s.all_free:
            d = np.array(v, dtype=float)
        else:
            d = v[s.free_slice].copy() if s.free_slice is not None else v[s.free]
        for ff in s.free_flyers:
            d[ff.lin] = _xyzquat_to_se3(q[ff.pose]).rotation.dot(v[ff.v_lin])
        if s.sliding:
            d = np.concatenate([d] + [np.linalg.lstsq(S, v[e.out_v], rcond=None)[0]
                                      for e, S in zip(s.sliding, self._basis)])
        return d

    def saturated(self, q: np.ndarray, delta: np.ndarray) -> np.ndarray | None:
        s = self._s
        if not len(s.vector_pairs) or not self._clamped:
            return None  # only a clamped coordinate can sit on its bound
        qi, ci = s.vector_pairs[:, 0], s.vector_pairs[:, 1]
        x, d = q[qi], delta[ci]
        out = ((x <= s.vector_lo) & (d < 0.0)) | ((x >= s.vector_hi) & (d > 0.0))
        return ci[out] if 1 in out.tobytes() else None

    def __repr__(self) -> str:
        return (
            f"ConstraintSet({self.name!r}, explicit={[e.name for e in self.explicit]}, "
            f"implicit={[c.name for c in self.implicit]})"
        )

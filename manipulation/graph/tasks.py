"""Task goals on the graph: the (tool, handle) pairs a ``goal.visit`` names, checked
against the compiled scene (every pattern matches a handle, the rules let the tool reach
it, the part stays where it is) with errors located in the problem file."""

from __future__ import annotations

import re
from dataclasses import dataclass

from manipulation.errors import ProblemError
from manipulation.graph.factory import deciding_rule
from manipulation.scene.builder import Scene


@dataclass(frozen=True)
class VisitTarget:
    """One handle a tool must visit, with the index of the ``goal.visit`` entry naming it."""

    gripper: str
    handle: str
    entry: int


def visit_targets(scene: Scene) -> tuple[VisitTarget, ...]:
    """The handles of ``goal.visit`` in the order written (a pattern's matches in the
    problem's order). Raises :class:`ProblemError` (exit 2), located, for an unknown
    tool, a pattern or name matching no handle, a handle visited twice, a handle of a
    movable object, or a pair the rules forbid."""
    loaded, problem = scene.loaded, scene.problem
    out: list[VisitTarget] = []
    seen: dict[str, int] = {}
    for i, v in enumerate(problem.goal.visit):
        if v.gripper not in scene.grippers:
            raise ProblemError(
                f"{loaded.where('goal', 'visit', i, 'gripper')}: goal.visit[{i}].gripper '{v.gripper}' is not a gripper; "
                f"the grippers are {', '.join(scene.grippers) or 'none'}. Name the tool as '<robot>/<gripper>'.")
        for h in _matched(scene, i):
            if h in seen:
                raise ProblemError(
                    f"{loaded.where('goal', 'visit', i, 'handles')}: handle '{h}' is visited by goal.visit[{seen[h]}] and "
                    f"again by goal.visit[{i}]; a handle is visited once. Remove it from one of the two.")
            seen[h] = i
            _check_fixed(scene, i, h)
            _check_allowed(scene, i, v.gripper, h)
            out.append(VisitTarget(v.gripper, h, i))
    return tuple(out)


def _matched(scene: Scene, i: int) -> list[str]:
    loaded = scene.loaded
    spec = scene.problem.goal.visit[i].handles
    names = list(scene.handles)
    if isinstance(spec, str):
        matched = [h for h in names if re.fullmatch(spec, h)]
        if not matched:
            raise ProblemError(
                f"{loaded.where('goal', 'visit', i, 'handles')}: the pattern '{spec}' of goal.visit[{i}].handles matches "
                f"no handle (a full match on '<object>/<handle>'); the handles are {', '.join(names) or 'none'}.")
        return matched
    for k, h in enumerate(spec):
        if h not in scene.handles:
            raise ProblemError(
                f"{loaded.where('goal', 'visit', i, 'handles', k)}: goal.visit[{i}].handles[{k}] '{h}' is not a handle; "
                f"the handles are {', '.join(names) or 'none'}.")
    return list(spec)


def _check_fixed(scene: Scene, i: int, h: str) -> None:
    obj = scene.handles[h].object
    if scene.problem.objects[obj].movable:
        loaded = scene.loaded
        key = ("objects", obj, "movable") if loaded.source.mark(("objects", obj, "movable")) else ("objects", obj)
        raise ProblemError(
            f"{loaded.where(*key)}: goal.visit[{i}] visits '{h}' of object '{obj}', which is movable: the "
            f"tool would grasp and carry it. A visited part stays where it is: set 'movable: false' on objects.{obj}.")


def _check_allowed(scene: Scene, i: int, gripper: str, h: str) -> None:
    rules = scene.problem.rules
    k = deciding_rule(rules, gripper, h)
    if k is not None and not rules[k].allow:
        raise ProblemError(
            f"{scene.loaded.where('rules', k)}: goal.visit[{i}] sends '{gripper}' to '{h}', but rules[{k}] forbids that "
            f"pair, so no state of the graph has the tool on it. Remove the handle from the visit, or let rules[{k}] "
            "(or an earlier rule) allow it.")

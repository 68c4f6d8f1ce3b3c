"""Reading a problem file: YAML with source positions, validation into :class:`Problem`,
and error messages that name the file, line, column, key, what was found and what was
expected."""

from __future__ import annotations

import difflib
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import yaml
from pydantic import BaseModel, ValidationError

from manipulation.errors import ProblemError
from manipulation.spec.models import Problem
from manipulation.spec.source import position_of_char, read_problem_text

Loc = tuple[str | int, ...]


@dataclass(frozen=True)
class Mark:
    line: int  # 1-based
    column: int  # 1-based


MAX_NESTING = 64
"""Deepest nesting of values in a problem file, the scalar at the bottom counted (the
bundled problems nest 8 deep)."""

MAX_VALUES = 20_000
"""Most values (scalars, mappings and lists) a problem file may expand to, each alias
counting as a copy of what its anchor holds: a few hundred bytes of aliases of aliases (a
"billion laughs") would otherwise expand to gigabytes, and the YAML scanner reads some
30 000 values a second. The bundled problems hold 300 at most."""


class _Refused(yaml.MarkedYAMLError):
    """Well-formed YAML that a problem file may not hold (too deep, too large, recursive)."""

    def __init__(self, problem: str, mark: yaml.Mark) -> None:
        super().__init__(problem=problem, problem_mark=mark)


class _PositionLoader(yaml.SafeLoader):
    """A SafeLoader that records where each mapping key and value starts, and refuses
    duplicate keys (PyYAML would silently keep the last one). Marks are keyed by the id
    of the constructed container, which lives as long as the document.

    Composition is bounded: nesting deeper than :data:`MAX_NESTING`, a document that
    expands to more than :data:`MAX_VALUES` values, and an alias inside the collection
    its anchor names (a recursive document) are refused at their position."""

    def __init__(self, stream: str) -> None:
        super().__init__(stream)
        self.key_value_marks: dict[int, dict[Any, tuple[Mark, Mark]]] = {}
        self.item_marks: dict[int, list[Mark]] = {}
        self._depth = 0
        self._expanded: dict[int, tuple[int, int]] = {}  # id(node) -> (values, levels) it expands to, once composed
        self._values = 0  # values of the expanded document so far

    def compose_node(self, parent: yaml.Node | None, index: Any) -> yaml.Node:
        event = self.peek_event()
        if isinstance(event, yaml.AliasEvent):
            target = self.anchors.get(event.anchor)
            if target is not None and id(target) not in self._expanded:
                raise _Refused(f"alias '*{event.anchor}' is inside the collection its anchor '&{event.anchor}' names, "
                               "so the document would contain itself; refer to another anchor or write the value out", event.start_mark)
            self._count(self._expanded[id(target)][0] if target is not None else 1, event.start_mark)
            return super().compose_node(parent, index)
        self._count(1, event.start_mark)
        self._depth += 1
        if self._depth > MAX_NESTING:
            raise _Refused(f"mappings and lists nest more than {MAX_NESTING} levels deep here; "
                           "a problem file needs far fewer: look for unclosed or repeated brackets", event.start_mark)
        try:
            node = super().compose_node(parent, index)
        finally:
            self._depth -= 1
        children = [self._expanded[id(child)] for child in _children(node)]
        height = 1 + max((h for _, h in children), default=0)
        if height > MAX_NESTING:  # through aliases: the nesting of what they repeat adds up
            raise _Refused(f"through its aliases, this value nests more than {MAX_NESTING} levels deep; "
                           "a problem file needs far fewer: look for aliases of aliases", event.start_mark)
        self._expanded[id(node)] = (1 + sum(n for n, _ in children), height)
        return node

    def _count(self, values: int, mark: yaml.Mark) -> None:
        """Count ``values`` more values of the expanded document; refuse past :data:`MAX_VALUES`
        as soon as it is crossed, before the rest is even scanned."""
        self._values += values
        if self._values > MAX_VALUES:
            raise _Refused(f"the document expands to more than {MAX_VALUES} values here (each alias '*name' counts as a "
                           "copy of what its anchor holds); a problem file needs far fewer: look for aliases of aliases "
                           "or a list that goes on", mark)


def _children(node: yaml.Node) -> list[yaml.Node]:
    if isinstance(node, yaml.SequenceNode):
        return node.value
    if isinstance(node, yaml.MappingNode):
        return [n for pair in node.value for n in pair]
    return []


def _construct_mapping(loader: _PositionLoader, node: yaml.MappingNode, deep: bool = False) -> dict:
    loader.flatten_mapping(node)
    mapping: dict = {}
    for key_node, value_node in node.value:
        if not isinstance(key_node, yaml.ScalarNode):
            kind = "list" if isinstance(key_node, yaml.SequenceNode) else "mapping"
            raise _Refused(f"a key is a {kind}: keys are names; write 'name: value'", key_node.start_mark)
        key = loader.construct_object(key_node, deep=True)
        marks = loader.key_value_marks.setdefault(id(mapping), {})
        if key in mapping:
            first = marks[key][0]
            raise _Refused(f"duplicate key '{key}'" + (f" (first at line {first.line})" if first else "")
                           + ": names must be unique; rename one of them", key_node.start_mark)
        mapping[key] = loader.construct_object(value_node, deep=deep)
        marks[key] = (
            Mark(key_node.start_mark.line + 1, key_node.start_mark.column + 1),
            Mark(value_node.start_mark.line + 1, value_node.start_mark.column + 1),
        )
    return mapping


def _construct_sequence(loader: _PositionLoader, node: yaml.SequenceNode, deep: bool = False) -> list:
    seq = [loader.construct_object(child, deep=deep) for child in node.value]
    loader.item_marks[id(seq)] = [Mark(c.start_mark.line + 1, c.start_mark.column + 1) for c in node.value]
    return seq


_PositionLoader.add_constructor(yaml.resolver.BaseResolver.DEFAULT_MAPPING_TAG, _construct_mapping)
_PositionLoader.add_constructor(yaml.resolver.BaseResolver.DEFAULT_SEQUENCE_TAG, _construct_sequence)


@dataclass(frozen=True)
class SourceMap:
    """Where each location of the parsed document came from."""

    root: Any
    marks: dict[Loc, Mark]

    def mark(self, loc: Loc) -> Mark | None:
        """The position of ``loc``, or of its nearest enclosing key when ``loc`` is missing."""
        for n in range(len(loc), -1, -1):
            m = self.marks.get(tuple(loc[:n]))
            if m is not None:
                return m
        return None


def _collect_marks(loader: _PositionLoader, node: Any, loc: Loc, out: dict[Loc, Mark], key_marks: bool) -> None:
    if isinstance(node, dict):
        for k, (kmark, vmark) in loader.key_value_marks.get(id(node), {}).items():
            # an unknown key is best shown at the key; a wrong value at the value
            out[loc + (k,)] = kmark if key_marks else vmark
            _collect_marks(loader, node[k], loc + (k,), out, key_marks)
    elif isinstance(node, list):
        for i, (child, m) in enumerate(zip(node, loader.item_marks.get(id(node), []))):
            out[loc + (i,)] = m
            _collect_marks(loader, child, loc + (i,), out, key_marks)


def parse_yaml(text: str, path: Path) -> tuple[Any, SourceMap, SourceMap]:
    """Parse YAML text; returns the document and its value and key source maps."""
    try:
        loader = _PositionLoader(text)
    except yaml.reader.ReaderError as e:  # a character YAML forbids; read_problem_text refuses them first
        line, column = position_of_char(text, e.position)
        raise ProblemError(f"{path}:{line}:{column}: {e.reason}: character U+{e.character:04X} is not allowed in YAML. Remove it.") from None
    try:
        doc = loader.get_single_data()
    except _Refused as e:
        m = e.problem_mark
        raise ProblemError(f"{path}:{m.line + 1}:{m.column + 1}: {e.problem}.") from None
    except yaml.MarkedYAMLError as e:
        m = e.problem_mark or e.context_mark
        where = f"{path}:{m.line + 1}:{m.column + 1}" if m else str(path)
        what = " ".join(str(x) for x in (e.context, e.problem) if x)
        raise ProblemError(f"{where}: YAML syntax error: {what}. Fix the YAML syntax at that position (indentation, a missing ':' or an unclosed bracket are the usual causes).") from None
    except yaml.YAMLError as e:
        raise ProblemError(f"{path}: YAML error: {e}") from None
    finally:
        loader.dispose()
    values: dict[Loc, Mark] = {(): Mark(1, 1)}
    keys: dict[Loc, Mark] = {(): Mark(1, 1)}
    _collect_marks(loader, doc, (), values, key_marks=False)
    _collect_marks(loader, doc, (), keys, key_marks=True)
    return doc, SourceMap(doc, values), SourceMap(doc, keys)


def _allowed_keys(model: type[BaseModel], loc: Loc, doc: Any) -> list[str]:
    """The keys the model accepts at the mapping that holds ``loc``'s last key."""
    current: Any = model
    node = doc
    for part in loc[:-1]:
        node = node[part] if isinstance(node, (dict, list)) else None
        current = _field_type(current, part, node)
        if current is None:
            return []
    if isinstance(current, type) and issubclass(current, BaseModel):
        return list(current.model_fields)
    return []


def _field_type(current: Any, part: str | int, node: Any) -> Any:
    import typing

    if isinstance(current, type) and issubclass(current, BaseModel):
        if isinstance(part, str) and part in current.model_fields:
            return _unwrap(current.model_fields[part].annotation, node)
        return None
    origin = typing.get_origin(current)
    if origin is dict:
        return _unwrap(typing.get_args(current)[1], node)
    if origin is list:
        return _unwrap(typing.get_args(current)[0], node)
    return None


def _unwrap(annotation: Any, node: Any) -> Any:
    """Reduce Optional/Union/Annotated to the member that fits ``node`` (a discriminated
    union is resolved by its ``type`` key)."""
    import typing

    origin = typing.get_origin(annotation)
    if origin is typing.Annotated:
        return _unwrap(typing.get_args(annotation)[0], node)
    if origin in (typing.Union, getattr(__import__("types"), "UnionType", None)):
        members = [a for a in typing.get_args(annotation) if a is not type(None)]
        models = [m for m in members if isinstance(m, type) and issubclass(m, BaseModel)]
        if isinstance(node, dict) and "type" in node:
            for m in models:
                lit = m.model_fields.get("type")
                if lit is not None and node["type"] in typing.get_args(lit.annotation):
                    return m
        if isinstance(node, dict) and models:
            return models[0]
        for m in members:
            if typing.get_origin(m) in (dict, list):
                if isinstance(node, dict if typing.get_origin(m) is dict else list):
                    return m
        return members[0] if len(members) == 1 else None
    return annotation


def _shown(name: Any) -> str:
    """A key as a message shows it: escaped where it holds characters that would not
    print, or break the message's line (a line or paragraph separator)."""
    text = str(name)
    return text if text.isprintable() else text.encode("unicode_escape").decode("ascii")


def _format_loc(loc: Loc) -> str:
    out = ""
    for part in loc:
        out += f"[{part}]" if isinstance(part, int) else (f".{_shown(part)}" if out else _shown(part))
    return out or "(top level)"


def _describe(value: Any) -> str:
    text = repr(value)
    return text if len(text) <= 60 else text[:57] + "..."


def _clean_loc(loc: Loc, doc: Any) -> Loc:
    """Drop pydantic's union-member tags (``'list[float]'``..., and the ``type`` value that
    selected a shape: ``shape.box.size``) that are not document keys."""
    out: list[str | int] = []
    node = doc
    for p in loc:
        if isinstance(p, str) and ("[" in p or p in {"function-after", "tagged-union"}):
            continue
        if isinstance(node, dict) and p not in node and node.get("type") == p:
            continue
        out.append(p)
        node = _child(node, p)
    return tuple(out)


_ABSENT = object()


def _child(node: Any, part: str | int) -> Any:
    """``node[part]``, or ``_ABSENT`` when the document has no such value."""
    if isinstance(node, dict) and part in node:
        return node[part]
    if isinstance(node, list) and isinstance(part, int) and 0 <= part < len(node):
        return node[part]
    return _ABSENT


def _message_for(err: dict, doc: Any, values: SourceMap, keys: SourceMap, path: Path) -> tuple[Mark | None, str]:
    loc = _clean_loc(tuple(err["loc"]), doc)
    if err["type"] == "missing" and loc and isinstance(loc[-1], int):  # a short tuple (xyz, size...)
        return values.mark(loc[:-1]), (f"{_format_loc(loc[:-1])}: too few values: item {loc[-1]} (counting from 0) is missing "
                                        f"(found {_describe(err.get('input'))}).")
    loc = _existing_prefix(doc, loc) if err["type"] != "missing" else loc
    key = _format_loc(loc)
    if err["type"] == "extra_forbidden":
        allowed = _allowed_keys(Problem, loc, doc)
        close = difflib.get_close_matches(str(loc[-1]), allowed, n=1)
        hint = f" Did you mean '{close[0]}'?" if close else ""
        expected = f" Expected one of: {', '.join(allowed)}." if allowed else ""
        return keys.mark(loc), f"unknown key '{_shown(loc[-1])}' in {_format_loc(loc[:-1])}.{hint}{expected}"
    if err["type"] == "missing":
        parent = _format_loc(loc[:-1])
        return keys.mark(loc[:-1]), f"missing required key '{_shown(loc[-1])}' in {parent}. Add it."
    found = _describe(err.get("input"))
    msg = err["msg"]
    if msg.startswith("Value error, "):
        msg = msg[len("Value error, "):]
    return values.mark(loc), f"{key}: {msg} (found {found})."


def _existing_prefix(doc: Any, loc: Loc) -> Loc:
    node = doc
    out: list[str | int] = []
    for part in loc:
        child = _child(node, part)
        out.append(part)
        if child is _ABSENT:
            return tuple(out) if isinstance(node, dict) else tuple(out[:-1])
        node = child
    return tuple(out)


def _union_prefix(err: dict, doc: Any) -> Loc | None:
    """Where a union member's type mismatch happened (the value's location), if ``err`` is
    one: its location ends in the member's tag, which is no key of the document."""
    if not (err["type"].endswith("_type") or err["type"] == "literal_error"):
        return None
    loc, node = tuple(err["loc"]), doc
    for i, part in enumerate(loc):
        child = _child(node, part)
        if child is _ABSENT:
            return loc[:i] if i == len(loc) - 1 else None
        node = child
    return None


def relevant_errors(errors: list[dict], doc: Any) -> list[dict]:
    """Pydantic reports a value that fits no member of a union once per member. Keep the
    errors of the member the value was meant for (one with errors inside it), or, when it
    fits none, one error that lists what each member expects."""
    prefixes = [_union_prefix(err, doc) for err in errors]
    # the locations that hold an error of another kind further in
    enclosing = {tuple(err["loc"])[:k] for err, q in zip(errors, prefixes) if q is None for k in range(len(err["loc"]))}
    out: list[dict] = []
    merged: dict[Loc, dict] = {}
    for err, prefix in zip(errors, prefixes):
        if prefix is None:
            out.append(err)
            continue
        if prefix in enclosing:
            continue
        if prefix in merged:
            if err["msg"] not in merged[prefix]["msg"]:
                merged[prefix]["msg"] += " or " + err["msg"].removeprefix("Input should be ")
            continue
        merged[prefix] = {**err, "loc": prefix}
        out.append(merged[prefix])
    return out


def validation_message(e: ValidationError, doc: Any, values: SourceMap, keys: SourceMap, path: Path) -> str:
    lines = []
    errors = relevant_errors(e.errors(), doc)
    for err in errors[:8]:
        mark, text = _message_for(err, doc, values, keys, path)
        where = f"{path}:{mark.line}:{mark.column}" if mark else str(path)
        lines.append(f"{where}: {text}")
    more = len(errors) - 8
    if more > 0:
        lines.append(f"... and {more} more error(s).")
    return "\n".join(lines)


@dataclass(frozen=True)
class LoadedProblem:
    """A validated problem with where it came from."""

    problem: Problem
    path: Path
    text: str
    source: SourceMap

    @property
    def directory(self) -> Path:
        return self.path.parent

    def where(self, *loc: str | int) -> str:
        """``file:line:column`` of a location in the document (for later-stage errors)."""
        m = self.source.mark(tuple(loc))
        return f"{self.path}:{m.line}:{m.column}" if m else str(self.path)


def load_problem(path: str | Path) -> LoadedProblem:
    """Read and validate a problem file. Raises :class:`ProblemError` with a located message."""
    path = Path(path)
    return parse_problem(read_problem_text(path), path)


def parse_problem(text: str, path: Path) -> LoadedProblem:
    doc, values, keys = parse_yaml(text, path)
    if not isinstance(doc, dict):
        raise ProblemError(f"{path}:1:1: a problem file is a YAML mapping with at least 'robots'; found {type(doc).__name__}.")
    try:
        problem = Problem.model_validate(doc)
    except ValidationError as e:
        raise ProblemError(validation_message(e, doc, values, keys, path)) from None
    return LoadedProblem(problem, path, text, values)

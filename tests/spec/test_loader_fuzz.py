"""The problem loader under random structural mutations of every bundled problem.

Keys are dropped, renamed and duplicated, values replaced by values of other types,
non-finite, huge or negative numbers, poses get unnormalised or zero quaternions,
contact polygons are emptied, reversed (clockwise) or made non-convex, and values are
shared or made to contain themselves (YAML anchors and aliases). Whatever comes out,
the loader (and ``manip validate``, which builds the scene too) ends in success or in a
located ``file:line:col`` message with exit code 2, within 10 s: never a traceback or
an internal error.

The examples are derandomized, so CI runs the same ones every time; set
``MANIP_FUZZ_EXAMPLES`` to a larger count to fuzz longer on a workstation.
"""

from __future__ import annotations

import contextlib
import copy
import io
import math
import os
import re
import signal
from pathlib import Path
from typing import Any

import pytest
import yaml
from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st

from manipulation.cli import main
from manipulation.errors import ProblemError
from manipulation.spec import parse_problem

PROBLEMS = Path(__file__).resolve().parents[2] / "problems"
BUNDLED = sorted(p.stem for p in PROBLEMS.glob("*.yaml"))
EXAMPLES = int(os.environ.get("MANIP_FUZZ_EXAMPLES", "30"))  # per bundled problem
CASE_SECONDS = 10

FUZZ = settings(
    max_examples=EXAMPLES, derandomize=True, database=None, deadline=None,
    suppress_health_check=[HealthCheck.too_slow, HealthCheck.data_too_large, HealthCheck.filter_too_much],
)

Loc = tuple[Any, ...]


class DuplicateKeys:
    """A mapping written with a repeated key (a Python dict cannot hold one)."""

    def __init__(self, pairs: list[tuple[Any, Any]]) -> None:
        self.pairs = pairs


class _Dumper(yaml.SafeDumper):
    pass


_Dumper.add_representer(DuplicateKeys, lambda d, m: d.represent_mapping("tag:yaml.org,2002:map", m.pairs))
_Dumper.add_representer(tuple, lambda d, t: d.represent_list(list(t)))


# ---------------------------------------------------------------- values
SPECIAL_NUMBERS = [math.nan, math.inf, -math.inf, 1e308, -1e308, 1e-320, 0.0, -0.0, -1.0, -1e6, 10**30, -(10**30), 10**400]
numbers = st.one_of(st.sampled_from(SPECIAL_NUMBERS), st.floats(), st.integers(-(10**40), 10**40))
scalars = st.one_of(st.none(), st.booleans(), numbers, st.text(max_size=12))
hostile_values = st.recursive(scalars, lambda inner: st.one_of(
    st.lists(inner, max_size=4), st.dictionaries(st.text(max_size=8), inner, max_size=3)), max_leaves=8)
quaternions = st.one_of(
    st.sampled_from([(0, 0, 0, 0), (0.0, 0.0, 0.0, 1e-12)]).map(list),  # a fresh list: later mutations edit it
    st.lists(st.one_of(numbers, st.floats(-3, 3)), min_size=4, max_size=4),
    st.lists(st.floats(-3, 3), min_size=0, max_size=6),
)


def locations(doc: Any, loc: Loc = (), above: frozenset[int] = frozenset()) -> list[Loc]:
    """Every location of the document, the root excluded, parents before children (a
    value that contains itself is entered once)."""
    out: list[Loc] = []
    items = doc.items() if isinstance(doc, dict) else enumerate(doc) if isinstance(doc, list) else ()
    for k, v in items:
        out.append(loc + (k,))
        if id(v) not in above:
            out.extend(locations(v, loc + (k,), above | {id(doc)}))
    return out


def at(doc: Any, loc: Loc) -> Any:
    for part in loc:
        doc = doc[part]
    return doc


def polygon_variant(polygon: list, how: str, draw) -> Any:
    if not all(isinstance(v, list) and len(v) == 3 and all(type(c) in (int, float) for c in v) for v in polygon[:8]) or not polygon:
        how = "random"  # an earlier mutation broke it already
    if how == "empty":
        return []
    if how == "two":
        return polygon[:2]
    if how == "clockwise":
        return polygon[::-1]
    if how == "non-convex":  # the centroid between two vertices: a reflex (or flat) corner
        n = len(polygon)
        centre = [sum(v[i] for v in polygon) / n for i in range(3)]
        return polygon[:1] + [centre] + polygon[1:]
    if how == "off-plane":
        return [list(v[:2]) + [v[2] + 0.05 * (i % 2)] for i, v in enumerate(polygon)]
    if how == "collinear":
        return [[0.0, 0.0, 0.0], [0.1, 0.0, 0.0], [0.2, 0.0, 0.0]]
    return [[draw(numbers) for _ in range(3)] for _ in range(draw(st.integers(0, 5)))]


POLYGON_EDITS = ["empty", "two", "clockwise", "non-convex", "off-plane", "collinear", "random"]
STRUCTURAL = ["drop", "rename", "duplicate", "retype", "self-alias"]
VALUE_LEVEL = ["number", "quaternion", "polygon", "number", "alias", "drop", "number", "rename"]


def mutate(draw, doc: Any, kinds: list[str]) -> Any:
    """One mutation of ``doc`` (in place where it can be; returns the new root)."""
    kind = draw(st.sampled_from(kinds))
    locs = locations(doc)
    if kind == "number":
        locs = [loc for loc in locs if isinstance(at(doc, loc), (int, float)) and not isinstance(at(doc, loc), bool)]
    elif kind == "quaternion":
        locs = [loc for loc in locs if isinstance(at(doc, loc), dict)
                and (loc[-1] in ("pose", "base") or {"xyz", "rpy", "quat"} & set(at(doc, loc)))]
    elif kind == "polygon":
        locs = [loc for loc in locs if loc[-1] == "polygon" and isinstance(at(doc, loc), list)]
    elif kind in ("rename", "duplicate"):
        locs = [loc for loc in locs if isinstance(loc[-1], str)]
    if not locs:
        return doc
    loc = draw(st.sampled_from(locs))
    parent, key = at(doc, loc[:-1]), loc[-1]
    if kind == "drop":
        del parent[key]
    elif kind == "rename":
        new = draw(st.one_of(st.sampled_from([key + "x", key[:-1], key.upper(), "", "a/b", "1" + key]), st.text(max_size=8)))
        parent[new] = parent.pop(key)
    elif kind == "duplicate":
        pairs = list(parent.items()) + [(key, draw(hostile_values))]
        if not loc[:-1]:
            return DuplicateKeys(pairs)
        at(doc, loc[:-2])[loc[-2]] = DuplicateKeys(pairs)
    elif kind == "retype":
        parent[key] = draw(hostile_values)
    elif kind == "number":
        parent[key] = draw(numbers)
    elif kind == "quaternion":
        parent[key] = {**parent[key], "quat": draw(quaternions)}
        if draw(st.booleans()):  # else both rotations are given
            parent[key].pop("rpy", None)
    elif kind == "polygon":
        parent[key] = polygon_variant(parent[key], draw(st.sampled_from(POLYGON_EDITS)), draw)
    elif kind == "alias":  # the same object at two places: the dumper writes an anchor and an alias
        parent[key] = at(doc, draw(st.sampled_from(locs)))
    elif kind == "self-alias":  # a value that contains itself
        container = at(doc, loc[: draw(st.integers(0, len(loc) - 1))])
        parent[key] = container
    return doc


@st.composite
def mutated_problem(draw, name: str, kinds: list[str]) -> str:
    """The text of bundled problem ``name`` after one to three mutations."""
    doc = copy.deepcopy(yaml.safe_load((PROBLEMS / f"{name}.yaml").read_text()))
    for _ in range(draw(st.integers(1, 3))):
        doc = mutate(draw, doc, kinds)
        if isinstance(doc, DuplicateKeys):
            break
    text = yaml.dump(doc, Dumper=_Dumper, sort_keys=False, default_flow_style=None, allow_unicode=True)
    if "retype" in kinds and draw(st.integers(1, 10)) == 7:  # now and then, a file cut short
        text = text[: draw(st.integers(1, len(text) - 1))]
    return text


class Hung(BaseException):
    """Raised by the alarm in a case that outlives :data:`CASE_SECONDS` (a BaseException,
    so that the CLI's handler of internal errors does not swallow it)."""


@contextlib.contextmanager
def time_limit(seconds: float):
    def expire(signum, frame):
        raise Hung(f"still running after {seconds} s")

    previous = signal.signal(signal.SIGALRM, expire)
    signal.setitimer(signal.ITIMER_REAL, seconds)
    try:
        yield
    finally:
        signal.setitimer(signal.ITIMER_REAL, 0)
        signal.signal(signal.SIGALRM, previous)


LOCATED = re.compile(r":\d+:\d+: ")


@pytest.fixture(scope="module")
def case_file(tmp_path_factory) -> Path:
    return tmp_path_factory.mktemp("fuzz") / "problem.yaml"


@pytest.mark.parametrize("name", BUNDLED)
def test_loader_accepts_or_locates_every_mutation(name: str, case_file: Path) -> None:
    @FUZZ
    @given(text=mutated_problem(name, STRUCTURAL + VALUE_LEVEL))
    def check(text: str) -> None:
        _parse_or_locate(text, case_file)

    check()


def _parse_or_locate(text: str, case_file: Path) -> None:
    with time_limit(CASE_SECONDS):
        try:
            parse_problem(text, case_file)
        except ProblemError as e:
            assert_located(str(e), case_file)


def assert_located(message: str, path: Path) -> None:
    """Every line of ``message`` starts with ``path:line:column: `` (but a closing
    '... and N more error(s).')."""
    for line in message.strip().splitlines():
        assert line.startswith("... and ") or (line.startswith(f"{path}:") and LOCATED.match(line, len(str(path)))), message


@pytest.mark.parametrize("name", BUNDLED)
def test_validate_accepts_or_locates_every_mutation(name: str, case_file: Path) -> None:
    """Through the scene builder: mutations that pass the schema end in exit 0 or 2 too."""

    @settings(FUZZ, max_examples=max(1, EXAMPLES // 3))
    @given(text=mutated_problem(name, VALUE_LEVEL))
    def check(text: str) -> None:
        _validate_or_locate(text, case_file)

    check()


def _validate_or_locate(text: str, case_file: Path) -> None:
    case_file.write_text(text)
    out = io.StringIO()
    with time_limit(CASE_SECONDS), contextlib.redirect_stdout(out), contextlib.redirect_stderr(out):
        code = main(["validate", str(case_file)])
    output = out.getvalue()
    assert code in (0, 2), output
    assert "Traceback" not in output and "internal error" not in output, output
    if code == 2:
        assert output.startswith("error: "), output
        assert_located(output.removeprefix("error: "), case_file)

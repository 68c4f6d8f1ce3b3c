"""Scenes of the bundled problems (built once per session) and HPP's own graph dumps."""

from __future__ import annotations

import re
from dataclasses import dataclass, field
from pathlib import Path

import pytest

from manipulation.scene import build_scene
from manipulation.scene.builder import Scene
from manipulation.spec import load_problem
from manipulation.spec.loader import parse_problem

ROOT = Path(__file__).resolve().parents[2]
PROBLEMS = ROOT / "problems"
# graphs HPP 9.0.2's ConstraintGraphFactory builds on the same problems (pyhpp), as dumped
# state by state and transition by transition with their factory constraints
DATA = Path(__file__).resolve().parent / "data"
HPP_DUMPS = {name: DATA / f"hpp_graph_{name}.txt" for name in ("box", "sphere1", "spheres2")}


@dataclass
class HppTransition:
    source: str
    target: str
    weight: int
    containing: str
    short: bool
    leaf: set[str] = field(default_factory=set)
    chain: tuple[str, ...] = ()


@dataclass
class HppGraph:
    states: dict[str, set[str]]  # name -> names of its constraints (as the factory gave them)
    transitions: dict[str, HppTransition]


_STATE = re.compile(r"state#\d+ '([^']+)'")
_EDGE = re.compile(r"edge#\d+ '([^']+)': '([^']+)' -> '([^']+)'  weight=(-?\d+)  in='([^']+)' ?(.*)")
_STATE_CONSTRAINT = re.compile(r"^\s+factory: (\S.*?) <")
_EDGE_CONSTRAINT = re.compile(r"factory path constraint: (\S.*?) <")
_CHAIN = re.compile(r"^\s+= (.*)")


def parse_hpp_dump(text: str) -> HppGraph:
    """The states, transitions and factory constraints of a ``dump_graph.py`` output."""
    states: dict[str, set[str]] = {}
    transitions: dict[str, HppTransition] = {}
    state = edge = None
    for line in text.splitlines():
        if m := _EDGE.search(line):
            edge, state = m.group(1), None
            transitions[edge] = HppTransition(m.group(2), m.group(3), int(m.group(4)), m.group(5), "short" in m.group(6))
        elif m := _STATE.search(line):
            state = m.group(1)
            states[state] = set()
        elif state and (m := _STATE_CONSTRAINT.search(line)):
            states[state].add(m.group(1))
        elif edge and (m := _EDGE_CONSTRAINT.search(line)):
            transitions[edge].leaf.add(m.group(1))
        elif edge and (m := _CHAIN.search(line)):
            transitions[edge].chain = tuple(re.findall(r"'([^']+)'", m.group(1)))
    return HppGraph(states, transitions)


@pytest.fixture(scope="session")
def hpp_dump():
    def load(name: str) -> HppGraph:
        return parse_hpp_dump(HPP_DUMPS[name].read_text())
    return load


def scene_from_text(text: str, name: str = "variant.yaml") -> Scene:
    """A scene from problem text; its relative paths resolve against problems/."""
    return build_scene(parse_problem(text, PROBLEMS / name))


def problem_text(name: str) -> str:
    return (PROBLEMS / f"{name}.yaml").read_text()


def without_object_surface(text: str) -> str:
    """Problem text with the first object's one-line contact surface ``bottom`` removed."""
    start = text.index("    contact_surfaces:\n      bottom:")
    end = text.index("\n", text.index("bottom:", start)) + 1
    return text[:start] + text[end:]


@pytest.fixture(scope="session")
def box_table() -> Scene:
    return build_scene(load_problem(PROBLEMS / "ur3_box_table.yaml"))


@pytest.fixture(scope="session")
def spheres() -> Scene:
    return build_scene(load_problem(PROBLEMS / "ur3_spheres.yaml"))


@pytest.fixture(scope="session")
def handover() -> Scene:
    return build_scene(load_problem(PROBLEMS / "dual_arm_handover.yaml"))

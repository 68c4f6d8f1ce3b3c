"""The constraint graph: states, transitions and waypoints compiled from the grippers,
handles, contact surfaces and rules of a problem, as HPP's graph factory does.

- ``symbols``: symbolic constraints (:class:`Grasp`, :class:`PreGrasp`,
  :class:`GraspComplement`, :class:`Placement`, :class:`PrePlacement`,
  :class:`PlacementComplement`, :class:`Balance`)
- ``model``: :class:`State`, :class:`Transition`, :class:`ConstraintGraph`
- ``factory``: :func:`compile_graph` (scene + rules -> graph)
- ``checks``: :func:`check_graph` (what to fix before planning)
- ``export``: DOT, JSON, SVG/PNG through Graphviz
"""

from .factory import GraphTooLarge, Inventory, compile_graph, deciding_rule, grasp_allowed, inventory
from .model import SUB_TRANSITION, ConstraintGraph, LevelSet, State, Transition, UnknownName
from .symbols import Balance, Constraint, Fixed, Grasp, GraspComplement, Placement, PlacementComplement, PreGrasp, PrePlacement

__all__ = [
    "SUB_TRANSITION",
    "Balance",
    "Constraint",
    "ConstraintGraph",
    "Grasp",
    "GraspComplement",
    "GraphTooLarge",
    "Inventory",
    "LevelSet",
    "Placement",
    "PlacementComplement",
    "Fixed",
    "PreGrasp",
    "PrePlacement",
    "State",
    "Transition",
    "UnknownName",
    "compile_graph",
    "deciding_rule",
    "grasp_allowed",
    "inventory",
]

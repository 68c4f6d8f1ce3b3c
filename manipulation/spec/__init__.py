"""The problem language: pydantic models, YAML loading with located errors, model files."""

from manipulation.spec.loader import LoadedProblem, load_problem, parse_problem
from manipulation.spec.models import Problem

__all__ = ["LoadedProblem", "Problem", "load_problem", "parse_problem"]

"""The JSON Schema of the problem language, generated from the pydantic models, so that
editors (YAML language servers) can complete and check problem files."""

from __future__ import annotations

import json
from pathlib import Path

from manipulation.spec.models import Problem

SCHEMA_ID = "manip/problem.schema.json"


def problem_json_schema() -> dict:
    schema = Problem.model_json_schema()
    schema["$schema"] = "https://json-schema.org/draft/2020-12/schema"
    schema["$id"] = SCHEMA_ID
    schema["title"] = "manip problem"
    return schema


def problem_json_schema_text() -> str:
    return json.dumps(problem_json_schema(), indent=2, sort_keys=True) + "\n"


def bundled_schema_path() -> Path:
    """``schemas/problem.schema.json`` at the top of the source tree."""
    return Path(__file__).resolve().parents[2] / "schemas" / "problem.schema.json"

import json

from manipulation.cli import main
from manipulation.spec.schema import bundled_schema_path, problem_json_schema, problem_json_schema_text


def test_schema_file_is_current() -> None:
    """schemas/problem.schema.json is generated: regenerate it with `manip schema -o schemas/problem.schema.json`."""
    assert bundled_schema_path().read_text() == problem_json_schema_text()


def test_schema_is_closed_and_documents_settings() -> None:
    schema = problem_json_schema()
    assert schema["additionalProperties"] is False
    assert "robots" in schema["required"]
    planner = schema["$defs"]["PlannerSettings"]["properties"]
    assert planner["timeout"]["default"] == 60.0 and planner["timeout"]["description"]


def test_schema_command_prints_json(capsys) -> None:
    assert main(["schema"]) == 0
    assert json.loads(capsys.readouterr().out)["title"] == "manip problem"

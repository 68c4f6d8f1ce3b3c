import json
import os
import stat
from pathlib import Path

import pytest

from manipulation.io import write_atomic, write_json_atomic


def test_write_atomic_gives_the_ordinary_file_mode(tmp_path: Path) -> None:
    path = tmp_path / "out" / "plan.json"
    write_json_atomic(path, {"a": 1})
    assert path.read_text() == '{\n "a": 1\n}\n'
    mask = os.umask(0)
    os.umask(mask)
    assert stat.S_IMODE(path.stat().st_mode) == 0o666 & ~mask


def test_failed_write_leaves_the_old_file_and_no_temporary(tmp_path: Path) -> None:
    path = tmp_path / "plan.json"
    path.write_text("old")

    with pytest.raises(TypeError):
        write_atomic(path, 12)  # type: ignore[arg-type]
    assert path.read_text() == "old"
    assert sorted(p.name for p in tmp_path.iterdir()) == ["plan.json"]


def test_json_text_keeps_arrays_of_numbers_on_one_line_and_strings_intact():
    from manipulation.io import json_text

    doc = {"q": [[0.5, -1e-05, None], [2, 3, 4]], "note": "a [1,\n2] b", "names": ["x", "y"], "empty": []}
    text = json_text(doc)
    assert json.loads(text) == doc
    assert '[0.5, -1e-05, null]' in text and '"a [1,\\n2] b"' in text
    assert len(text.splitlines()) == 12  # braces, 4 keys, the 2 rows of q and the 2 names


@pytest.mark.parametrize("content, words", [
    (None, "no such report file"),
    ("{not json", "not a JSON report file"),
    ("[" * 100_000 + "]" * 100_000, "nests thousands of levels deep"),
])
def test_read_json_names_the_file_and_the_fix(tmp_path: Path, content: str | None, words: str) -> None:
    from manipulation.execution.report_file import ReportFileError, read_report

    path = tmp_path / "report.json"
    if content is not None:
        path.write_text(content)
    with pytest.raises(ReportFileError) as e:
        read_report(path)
    assert words in str(e.value) and str(path) in str(e.value) and "manip execute" in str(e.value)

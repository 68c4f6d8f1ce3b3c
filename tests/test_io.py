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

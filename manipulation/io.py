"""Writing artifacts atomically: a reader never sees a half-written file, and an error or
Ctrl-C leaves whatever was there before.

Small files are written whole (:func:`write_atomic`); a file written as it goes (a video,
an MCAP log) is written into :class:`AtomicFile`'s temporary beside the target and moved
into place only when complete."""

from __future__ import annotations

import json
import os
import re
import tempfile
from pathlib import Path
from typing import Any

from manipulation.errors import ManipError


class OutputError(ManipError):
    """An output file cannot be written (no permission, not a folder, disk full)."""

    exit_code = 2


def _unwritable(path: Path, e: OSError) -> OutputError:
    blocking = next((p for p in path.parents if p.exists() and not p.is_dir()), None)
    why = f"'{blocking}' is a file, not a folder" if blocking is not None else (e.strerror or str(e))
    return OutputError(f"{path}: cannot write it ({why}). Give a path in a folder you can write to.")


class AtomicFile:
    """A temporary file beside ``path`` (``.tmp``) that :meth:`commit` moves onto ``path``
    and :meth:`discard` removes. An :class:`OutputError` names ``path`` when it cannot be
    written."""

    def __init__(self, path: str | Path, suffix: str = "") -> None:
        self.path = Path(path)
        try:
            self.path.parent.mkdir(parents=True, exist_ok=True)
            fd, tmp = tempfile.mkstemp(prefix=f".{self.path.name}.", suffix=suffix, dir=self.path.parent)
        except OSError as e:
            raise _unwritable(self.path, e) from None
        os.close(fd)
        self.tmp = Path(tmp)

    def commit(self) -> None:
        try:
            # mkstemp creates the file private; give it the mode an ordinary open() would
            os.chmod(self.tmp, 0o666 & ~_umask())
            os.replace(self.tmp, self.path)
        except OSError as e:
            self.discard()
            raise _unwritable(self.path, e) from None

    def discard(self) -> None:
        self.tmp.unlink(missing_ok=True)


def write_atomic(path: str | Path, data: str | bytes) -> None:
    out = AtomicFile(path)
    try:
        with open(out.tmp, "wb" if isinstance(data, bytes) else "w") as f:
            f.write(data)
    except OSError as e:
        out.discard()
        raise _unwritable(out.path, e) from None
    except BaseException:
        out.discard()
        raise
    out.commit()


_NUMBER = r"(?:-?(?:\d[\d.eE+-]*|Infinity)|NaN|null)"
_NUMBER_ARRAY = re.compile(rf"\[(?:\s*{_NUMBER}\s*,)*\s*{_NUMBER}\s*\]")


def json_text(obj: Any) -> str:
    """``obj`` as indented JSON with every array of numbers on one line (a trajectory
    would take a line per number). Only arrays that indentation broke over lines are
    joined: a JSON string holds no raw newline, so no string is touched."""
    text = json.dumps(obj, indent=1)
    return _NUMBER_ARRAY.sub(lambda m: ", ".join(x.strip() for x in m.group(0)[1:-1].split(",")).join("[]")
                             if "\n" in m.group(0) else m.group(0), text) + "\n"


def write_json_atomic(path: str | Path, obj: Any) -> None:
    write_atomic(path, json_text(obj))


def read_json(path: Path, error: type[ManipError], what: str, origin: str) -> Any:
    """The JSON value in ``path``, or ``error`` naming ``path`` when it is missing,
    unreadable, not JSON or nested too deep to parse. ``what`` names the file ("plan file")
    and ``origin`` says what writes one, the fix in each message."""
    try:
        return json.loads(path.read_text())
    except FileNotFoundError:
        raise error(f"{path}: no such {what}. {origin}") from None
    except (json.JSONDecodeError, UnicodeDecodeError) as e:
        raise error(f"{path}: not a JSON {what} ({e}). {origin}") from None
    except RecursionError:
        raise error(f"{path}: not a {what}: its JSON nests thousands of levels deep. {origin}") from None
    except OSError as e:
        raise error(f"{path}: cannot read the {what} ({e.__class__.__name__}: {e.strerror or e}).") from None


def _umask() -> int:
    mask = os.umask(0)
    os.umask(mask)
    return mask

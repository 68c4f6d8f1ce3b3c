"""Reading a problem file's text with bounded time and memory.

A problem file is UTF-8 text of at most :data:`MAX_PROBLEM_BYTES`. Whatever breaks
these rules is refused before YAML parsing, with the line and column of the first
offending byte: a file past the limit is read only up to it (a 100 MB file costs what a
1 MiB one costs), an invalid UTF-8 sequence and a control character YAML forbids are
located where they are.
"""

from __future__ import annotations

import os
import re
from pathlib import Path

from manipulation.errors import ProblemError

MAX_PROBLEM_BYTES = 1 << 20
"""Largest problem file (1 MiB): hand-written problems are a few kilobytes; models and
meshes live in their own files."""

# the characters YAML 1.1 forbids in a stream (PyYAML's reader refuses the same set)
_NOT_PRINTABLE = re.compile("[^\x09\x0A\x0D\x20-\x7E\x85\xA0-\uD7FF\uE000-\uFFFD\U00010000-\U0010FFFF]")


def position_of_byte(data: bytes, offset: int) -> tuple[int, int]:
    """1-based (line, column) of byte ``offset`` of UTF-8 ``data``; the column counts characters."""
    line_start = data.rfind(b"\n", 0, offset) + 1
    column = len(data[line_start:offset].decode("utf-8", errors="replace")) + 1
    return data.count(b"\n", 0, offset) + 1, column


def position_of_char(text: str, index: int) -> tuple[int, int]:
    """1-based (line, column) of character ``index`` of ``text``."""
    return text.count("\n", 0, index) + 1, index - (text.rfind("\n", 0, index) + 1) + 1


def read_problem_text(path: Path, limit: int | None = None) -> str:
    """The text of problem file ``path``; :class:`ProblemError` (located) when it cannot be
    read, is larger than ``limit`` bytes (default :data:`MAX_PROBLEM_BYTES`), is not
    UTF-8 or holds a control character."""
    limit = MAX_PROBLEM_BYTES if limit is None else limit
    data, size = _read_bounded(path, limit)
    if len(data) > limit:
        line, column = position_of_byte(data, limit)
        total = f"the file has {size} bytes" if size > limit else "the file goes on"
        raise ProblemError(
            f"{path}:{line}:{column}: the problem file is too large: {total}, and a problem file may have at most "
            f"{limit} bytes{f' ({limit >> 20} MiB)' if limit % (1 << 20) == 0 else ''}. Keep meshes and models in their own files and name them with "
            f"'file:' or 'urdf:'; check that this is the problem file you meant.")
    try:
        text = data.decode("utf-8")
    except UnicodeDecodeError as e:
        line, column = position_of_byte(data, e.start)
        raise ProblemError(
            f"{path}:{line}:{column}: byte 0x{data[e.start]:02x} is not valid UTF-8 ({e.reason}). Problem files are "
            "UTF-8 text: save the file as UTF-8, or remove that byte.") from None
    bad = _NOT_PRINTABLE.search(text)
    if bad is not None:
        line, column = position_of_char(text, bad.start())
        raise ProblemError(
            f"{path}:{line}:{column}: control character U+{ord(bad.group()):04X} is not allowed in YAML. "
            "Remove it (tabs, line feeds and carriage returns are the only control characters a problem file may hold).")
    return text


def _read_bounded(path: Path, limit: int) -> tuple[bytes, int]:
    """At most ``limit + 1`` bytes of ``path`` and the file's size (0 for a pipe or device)."""
    try:
        with path.open("rb") as f:
            size = os.fstat(f.fileno()).st_size
            return f.read(limit + 1), size
    except FileNotFoundError:
        raise ProblemError(f"{path}: no such file. Check the path; bundled problems are in problems/.") from None
    except OSError as e:
        raise ProblemError(f"{path}: cannot read the problem file ({e.__class__.__name__}: {e.strerror or e}).") from None

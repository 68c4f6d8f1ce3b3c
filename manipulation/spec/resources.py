"""Resolving model files offline: ``package://`` URIs from the installed model packages
(example-robot-data, hpp-environments), or paths relative to the problem file."""

from __future__ import annotations

import functools
import importlib.metadata as md
from pathlib import Path

from manipulation.errors import ProblemError

_MODEL_DISTRIBUTIONS = ("example-robot-data", "hpp-environments")


@functools.cache
def package_share_dirs() -> tuple[Path, ...]:
    """The ``share`` folders that hold ROS-style packages of the installed model distributions."""
    dirs: list[Path] = []
    for dist in _MODEL_DISTRIBUTIONS:
        try:
            share = Path(md.distribution(dist).locate_file("cmeel.prefix/share")).resolve()
        except md.PackageNotFoundError:
            continue
        if share.is_dir() and share not in dirs:
            dirs.append(share)
    return tuple(dirs)


def known_packages() -> list[str]:
    return sorted({p.name for d in package_share_dirs() for p in d.iterdir() if p.is_dir()})


def resolve_uri(uri: str, base_dir: Path, where: str = "") -> Path:
    """The file a ``package://pkg/rel`` URI or a relative/absolute path names.

    Raises :class:`ProblemError` naming the URI, where it was written and what exists."""
    prefix = f"{where}: " if where else ""
    if uri.startswith("package://"):
        rest = uri[len("package://"):]
        pkg, _, rel = rest.partition("/")
        for share in package_share_dirs():
            candidate = share / pkg / rel
            if candidate.is_file():
                return candidate
        if not any((share / pkg).is_dir() for share in package_share_dirs()):
            raise ProblemError(
                f"{prefix}'{uri}' resolves nowhere: no package '{pkg}' is installed. "
                f"Known packages: {', '.join(known_packages()) or 'none (install example-robot-data and hpp-environments)'}."
            )
        raise ProblemError(f"{prefix}'{uri}' resolves nowhere: package '{pkg}' has no file '{rel}'. Check the path inside the package.")
    path = Path(uri)
    if not path.is_absolute():
        path = base_dir / path
    if not path.is_file():
        raise ProblemError(f"{prefix}model file '{uri}' not found (looked for {path}). Paths are relative to the problem file; use package://example-robot-data/... for bundled robots.")
    return path


def package_dirs() -> list[str]:
    """Folders pinocchio needs to resolve ``package://`` mesh URIs inside URDFs."""
    return [str(d) for d in package_share_dirs()]

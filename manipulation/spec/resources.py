"""Resolving model files offline: ``package://`` URIs from the installed model packages
(example-robot-data, hpp-environments), or paths relative to the problem file."""

from __future__ import annotations

import functools
import importlib.metadata as md
import xml.etree.ElementTree as ET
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


def _package_dir(pkg: str) -> Path | None:
    """The folder of installed package ``pkg`` (``None`` if none is; ``..`` is no package)."""
    if pkg in ("", ".", "..") or "\\" in pkg:
        return None
    return next((share / pkg for share in package_share_dirs() if (share / pkg).is_dir()), None)


def allowed_root(uri: str, base_dir: Path) -> Path:
    """The folder the file ``uri`` names must lie in: its package's for ``package://pkg/...``,
    else ``base_dir`` (the problem's folder), so that a model cannot reach the rest of the disk."""
    if uri.startswith("package://"):
        pkg = uri[len("package://"):].partition("/")[0]
        return _package_dir(pkg) or base_dir
    return base_dir


def _check_inside(uri: str, path: Path, root: Path, prefix: str, kind: str) -> None:
    resolved, top = path.resolve(), root.resolve()
    if resolved.is_relative_to(top):
        return
    if uri.startswith("package://"):
        raise ProblemError(f"{prefix}{kind} '{uri}' resolves to {resolved}, outside its package {top}: a package:// path "
                           "must stay inside its package. Remove the '..' that leaves it.")
    raise ProblemError(
        f"{prefix}{kind} '{uri}' resolves to {resolved}, outside {top}: model files must lie in the folder of the "
        "problem file (or below it) or in an installed package. Copy the file next to the problem file, or name it "
        "with package://<package>/<path inside the package>.")


def resolve_uri(uri: str, base_dir: Path, where: str = "", root: Path | None = None, kind: str = "model file") -> Path:
    """The file a ``package://pkg/rel`` URI or a relative/absolute path names.

    A package URI must stay inside its package, a path inside ``root`` (default
    ``base_dir``). Raises :class:`ProblemError` naming the URI, where it was written and
    what exists or what the file must lie in."""
    prefix = f"{where}: " if where else ""
    if uri.startswith("package://"):
        rest = uri[len("package://"):]
        pkg, _, rel = rest.partition("/")
        package = _package_dir(pkg)
        if package is None:
            raise ProblemError(
                f"{prefix}'{uri}' resolves nowhere: no package '{pkg}' is installed. "
                f"Known packages: {', '.join(known_packages()) or 'none (install example-robot-data and hpp-environments)'}."
            )
        for share in package_share_dirs():
            candidate = share / pkg / rel
            _check_inside(uri, candidate, share / pkg, prefix, kind)
            if candidate.is_file():
                return candidate
        raise ProblemError(f"{prefix}'{uri}' resolves nowhere: package '{pkg}' has no file '{rel}'. Check the path inside the package.")
    path = Path(uri)
    if not path.is_absolute():
        path = base_dir / path
    _check_inside(uri, path, base_dir if root is None else root, prefix, kind)
    if not path.is_file():
        raise ProblemError(f"{prefix}{kind} '{uri}' not found (looked for {path}). Paths are relative to the problem file; use package://example-robot-data/... for bundled robots.")
    return path


def urdf_mesh_files(urdf: Path, root: Path, where: str) -> list[Path]:
    """The mesh files URDF ``urdf`` names (``<mesh filename>``), each resolved relative to
    the URDF and refused when it lies outside its package or ``root`` (the folder the
    URDF itself had to lie in) or does not exist."""
    try:
        tree = ET.fromstring(urdf.read_bytes())
    except ET.ParseError as e:
        raise ProblemError(f"{where}: cannot parse URDF '{urdf}' ({e}). Check that it is a valid URDF.") from None
    return [resolve_uri(mesh.get("filename", ""), urdf.parent, f"{where}: in URDF '{urdf.name}'", root, kind="mesh")
            for mesh in tree.iter("mesh") if "filename" in mesh.attrib]


def package_dirs() -> list[str]:
    """Folders pinocchio needs to resolve ``package://`` mesh URIs inside URDFs."""
    return [str(d) for d in package_share_dirs()]

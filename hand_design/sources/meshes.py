"""Mesh references of a URDF resolved to files on disk, without ROS or ``ROS_PACKAGE_PATH``.

``package://NAME/REST`` (or ``model://``) is looked for in each user-given package folder (``NAME`` itself or
a folder with a child ``NAME``), then in the URDF's folder, its ancestors and their children; ``file://`` and
absolute paths are taken as they are; a relative path resolves against the URDF's folder. Elements whose mesh
cannot be found (or is no regular file, or too large) are removed, with one warning.
"""

from __future__ import annotations

import logging
import os
import xml.etree.ElementTree as ET
from collections.abc import Iterable, Mapping, Sequence
from dataclasses import dataclass, field
from pathlib import Path
from urllib.parse import unquote, urlparse

from ..exceptions import ModelError
from .models import usable_asset

logger = logging.getLogger(__name__)

#: URI schemes whose first path component names a package.
PACKAGE_SCHEMES = ("package://", "model://")


@dataclass(frozen=True)
class ResolvedMeshes:
    """The outcome of :func:`resolve_mesh_paths`."""

    urdf: str
    package_dirs: tuple[str, ...] = ()
    missing: tuple[str, ...] = ()
    resolved: Mapping[str, str] = field(default_factory=dict)


def package_candidates(
    name: str, urdf_path: str | os.PathLike[str] | None, package_dirs: Iterable[str] = ()
) -> list[Path]:
    """Existing folders that may be package ``name``, in search order, no repeats.

    ``package_dirs`` first, then the URDF's folder and every ancestor: each as the package itself, and for a
    child ``name``.
    """
    out: list[Path] = []

    def consider(folder: Path) -> None:
        for candidate in (folder, folder / name) if folder.name == name else (folder / name,):
            if candidate.is_dir() and candidate not in out:
                out.append(candidate)

    for d in package_dirs:
        consider(Path(d).expanduser().absolute())
    if urdf_path is not None:
        start = Path(urdf_path).expanduser().absolute().parent
        for folder in (start, *start.parents):
            consider(folder)
    return out


def _split_package(ref: str) -> tuple[str, str] | None:
    for scheme in PACKAGE_SCHEMES:
        if ref.startswith(scheme):
            name, _, rest = ref[len(scheme) :].partition("/")
            return name, rest
    return None


def resolve_reference(
    ref: str, urdf_path: str | os.PathLike[str] | None, package_dirs: Sequence[str] = ()
) -> tuple[Path | None, Path | None]:
    """The file a mesh reference names (None if no usable file is there) and the package folder it was found in."""
    pkg = _split_package(ref)
    if pkg is not None:
        name, rest = pkg
        for folder in package_candidates(name, urdf_path, package_dirs):
            path = folder / rest
            if usable_asset(path):
                return path, folder
        return None, None
    if ref.startswith("file://"):
        parsed = urlparse(ref)
        path = Path(unquote(parsed.netloc + parsed.path))
    else:
        path = Path(ref).expanduser()
    if not path.is_absolute():
        base = Path(urdf_path).expanduser().absolute().parent if urdf_path is not None else Path.cwd()
        path = base / path
    path = Path(os.path.normpath(path))
    return (path, None) if usable_asset(path) else (None, None)


def resolve_mesh_paths(
    urdf_text: str, urdf_path: str | os.PathLike[str] | None = None, package_dirs: Sequence[str] = ()
) -> ResolvedMeshes:
    """Resolve the mesh references of a URDF to absolute paths (see the module docstring for the rules).

    ``urdf_path``: the file it was read from (None: relative references resolve against the working directory,
    packages are looked for in ``package_dirs`` only, the ``--package-dir`` folders). Missing references are
    logged as one warning; text that is no well-formed XML is a ModelError.
    """
    user_dirs = [str(Path(d).expanduser().absolute()) for d in package_dirs]
    try:
        root = ET.fromstring(urdf_text, parser=ET.XMLParser(target=ET.TreeBuilder(insert_comments=True)))
    except ET.ParseError as exc:
        raise ModelError(f"the URDF is not well-formed XML: {exc}") from None
    resolved: dict[str, str] = {}
    missing: list[str] = []
    found_dirs: list[str] = []
    changed = False
    for parent in list(root.iter()):
        for element in list(parent):
            if element.tag not in ("visual", "collision"):
                continue
            for mesh in element.iter("mesh"):
                ref = mesh.get("filename")
                if ref is None:
                    continue
                path, package = resolve_reference(ref, urdf_path, user_dirs)
                if path is None:
                    if ref not in missing:
                        missing.append(ref)
                    parent.remove(element)
                    changed = True
                    break
                resolved[ref] = str(path)
                if package is not None and str(package.parent) not in found_dirs:
                    found_dirs.append(str(package.parent))
                if ref != str(path):
                    mesh.set("filename", str(path))
                    changed = True
    if missing:
        where = f" (URDF folder {Path(urdf_path).expanduser().absolute().parent})" if urdf_path is not None else ""
        hint = (
            "; give the folder that holds the package (package_dirs=, --package-dir DIR)"
            if any(_split_package(m) for m in missing)
            else ""
        )
        logger.warning(
            "%d mesh file%s not found, the hand is drawn without %s: %s%s%s",
            len(missing),
            "" if len(missing) == 1 else "s",
            "it" if len(missing) == 1 else "them",
            ", ".join(missing),
            where,
            hint,
        )
    text = ET.tostring(root, encoding="unicode") if changed else urdf_text
    dirs = tuple(dict.fromkeys([*found_dirs, *user_dirs]))
    return ResolvedMeshes(text, dirs, tuple(missing), resolved)

"""Which files a recording may inline: a COLLADA mesh's textures, by a rule.

A ``.dae`` mesh names its textures in ``<library_images><image><init_from>``, and the
viewer's loader (Pinocchio's) reads whatever file that names and inlines it, base64, into
the scene, and so into a recording the user may share. A hostile mesh could name
``/etc/passwd`` or ``../../.ssh/id_rsa``. The rule: a texture is inlined only if

- it is an image by its content (PNG, JPEG, GIF or BMP signature), and
- its real path (symlinks resolved) lies under the mesh's own folder, the URDF's folder or
  one of the robot's package folders.

A mesh naming anything else is given to the loader as a sanitized copy (in a private
temporary folder, removed at exit) without those images, its kept textures named by their
absolute paths; what was skipped is reported once per mesh (a :class:`TextureWarning`).
The COLLADA file itself is parsed without entity expansion or network access.
"""

from __future__ import annotations

import atexit
import os
import shutil
import tempfile
import warnings
from pathlib import Path
from typing import Any

#: the signatures of the image files a recording may inline
IMAGE_SIGNATURES = (b"\x89PNG\r\n\x1a\n", b"\xff\xd8\xff", b"GIF87a", b"GIF89a", b"BM")
_COLLADA = "{http://www.collada.org/2005/11/COLLADASchema}"


class TextureWarning(UserWarning):
    """A mesh named a texture outside the robot's folders, or a file that is not an image:
    it was left out of the scene (and of any recording)."""


def is_image(path: Path) -> bool:
    """Whether the file at ``path`` is a PNG, JPEG, GIF or BMP image by its first bytes (its
    name is not trusted); False for a file that cannot be read."""
    try:
        with open(path, "rb") as fh:
            head = fh.read(8)
    except OSError:
        return False
    return any(head.startswith(sig) for sig in IMAGE_SIGNATURES)


def _within(path: Path, roots: list[Path]) -> bool:
    return any(path == root or root in path.parents for root in roots)


def allowed_roots(robot: Any, mesh: Path) -> list[Path]:
    """The folders a mesh's textures may come from (real paths)."""
    roots = [mesh.resolve().parent]
    urdf = getattr(robot, "urdf_path", None)
    if urdf:
        roots.append(Path(urdf).resolve().parent)
    roots += [Path(d).resolve() for d in getattr(robot, "package_dirs", ()) if d]
    return roots


def sanitized_mesh(mesh_path: str, robot: Any) -> tuple[str, list[str]]:
    """The mesh path to give the loader, and the textures left out (as the mesh names them).

    The path is the mesh itself where all its textures pass the rule (or it names none),
    else a sanitized copy."""

    mesh = Path(mesh_path)
    if mesh.suffix.lower() != ".dae" or not mesh.is_file():
        return mesh_path, []
    roots = allowed_roots(robot, mesh)
    key = (str(mesh.resolve()), mesh.stat().st_mtime_ns, tuple(str(r) for r in roots))
    if key in _done:  # the same mesh again (the ghost, another run): its copy, reported once
        return _done[key]
    _done[key] = result = _sanitize(mesh, roots, mesh_path)
    return result


def _sanitize(mesh: Path, roots: list[Path], mesh_path: str) -> tuple[str, list[str]]:
    from lxml import etree

    parser = etree.XMLParser(resolve_entities=False, no_network=True, load_dtd=False, huge_tree=False)
    try:
        tree = etree.parse(str(mesh), parser)
    except (etree.XMLSyntaxError, OSError):
        return mesh_path, []  # the loader reports a broken mesh its own way
    skipped: list[str] = []
    for element in tree.iter(f"{_COLLADA}init_from", "init_from"):
        parent = element.getparent()
        if parent is None or etree.QName(parent).localname != "image" or not element.text:
            continue
        named = element.text.strip()
        candidate = Path(named)
        if named.startswith("file://"):
            candidate = Path(named[len("file://") :])
        real = (candidate if candidate.is_absolute() else mesh.parent / candidate).resolve()
        if _within(real, roots) and real.is_file() and is_image(real):
            if not candidate.is_absolute():
                element.text = str(real)  # the copy lives elsewhere: name the texture absolutely
            continue
        skipped.append(named)
        parent.getparent().remove(parent)
    if not skipped:
        return mesh_path, []
    folder = _private_folder()
    copy = folder / f"{len(os.listdir(folder))}-{mesh.name}"
    tree.write(str(copy), xml_declaration=True, encoding="utf-8")
    warnings.warn(
        f"mesh {mesh}: left out {len(skipped)} texture(s) outside the robot's folders or not images "
        f"({', '.join(skipped[:3])}{', ...' if len(skipped) > 3 else ''})",
        TextureWarning,
        stacklevel=3,
    )
    return str(copy), skipped


_folder: Path | None = None
#: meshes already looked at: (real path, mtime, roots) -> what sanitized_mesh returned
_done: dict[tuple[str, int, tuple[str, ...]], tuple[str, list[str]]] = {}


def _private_folder() -> Path:
    global _folder
    if _folder is None:
        _folder = Path(tempfile.mkdtemp(prefix="smcpin-meshes-"))
        atexit.register(shutil.rmtree, _folder, True)
    return _folder


def safe_geometry(geometry: Any, robot: Any) -> Any:
    """A copy of a Pinocchio GeometryModel whose COLLADA meshes name only textures the rule
    allows (the original where nothing had to change)."""
    replacements = {}
    for i, obj in enumerate(geometry.geometryObjects):
        path, skipped = sanitized_mesh(obj.meshPath, robot)
        if skipped:
            replacements[i] = path
    if not replacements:
        return geometry
    safe = geometry.copy()
    for i, path in replacements.items():
        safe.geometryObjects[i].meshPath = path
    return safe

"""Mesh file formats. :func:`load_mesh` picks the reader by file extension."""

from __future__ import annotations

import struct
from pathlib import Path

from core.errors import GraphSeamError, MeshError
from core.limits import brief_text
from core.mesh import Mesh

MESH_SUFFIXES = (".obj", ".ply", ".gltf", ".glb")


def load_mesh(path: str | Path, group: str | None = None) -> Mesh:
    """Load a triangle mesh (OBJ, PLY, glTF, GLB). ``group`` selects one OBJ group (``g`` name) or the glTF mesh
    instances whose node or mesh has that name.

    Raises :class:`~core.errors.MeshError` naming the file and the problem.
    """
    path = Path(path)
    if not path.exists():
        raise MeshError(path, "file not found")
    if path.is_dir():
        raise MeshError(path, "is a folder, not a mesh file")
    if not path.is_file():
        # A pipe or device would block or never end; only plain files are meshes.
        raise MeshError(path, "not a regular file")
    suffix = path.suffix.lower()
    if suffix not in MESH_SUFFIXES:
        raise MeshError(path, f"unsupported file type {suffix or '(no suffix)'!r} "
                              f"(use one of {', '.join(MESH_SUFFIXES)})")
    if group is not None and suffix not in (".obj", ".gltf", ".glb"):
        raise MeshError(path, "--group applies to OBJ and glTF files only")
    try:
        if suffix == ".obj":
            from core.io.obj import read_obj
            mesh = read_obj(path, group=group)
        elif suffix == ".ply":
            from core.io.ply import read_ply
            mesh = read_ply(path)
        else:
            from core.io.gltf import read_gltf
            mesh = read_gltf(path, group=group)
    except GraphSeamError:
        raise
    except (ValueError, IndexError, KeyError, TypeError, OverflowError, MemoryError, RecursionError,
            struct.error) as exc:
        # A reader missed a malformed case: still one clear error naming the file, never a traceback.
        raise MeshError(path, f"cannot be read as {suffix[1:].upper()} ({type(exc).__name__}: "
                              f"{brief_text(exc, 160)})") from None
    from core.io.validate import validate_mesh
    return validate_mesh(mesh, path)


def is_scanned(path: Path, root: Path) -> bool:
    """Whether a folder scan below ``root`` takes ``path``: a mesh suffix, and no hidden file or folder on the way
    (``.name``: where editors, version control and GraphSeam's own temporary files live; an interrupted write
    leaves ``.<name>.<random>.tmp``)."""
    if path.suffix.lower() not in MESH_SUFFIXES:
        return False
    parts = path.relative_to(root).parts
    return not any(part.startswith(".") for part in parts)


def find_mesh_files(paths) -> list[Path]:
    """Expand files and folders (searched recursively, skipping hidden files and folders) into a sorted list of
    mesh files. A file named explicitly is kept as it is."""
    out: list[Path] = []
    for p in paths:
        p = Path(p)
        if p.is_dir():
            out += sorted(q for q in p.rglob("*") if is_scanned(q, p) and q.is_file())
        else:
            out.append(p)
    return out

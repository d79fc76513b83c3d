"""Writing a finished UV map: OBJ with ``vt`` (``f v/vt``), glTF/GLB with ``TEXCOORD_0``, and the JSON report.

The OBJ keeps the mesh's vertices and the artist's polygons: the quads and n-gons the reader split are written back
as they were, with the new UVs (``triangulate=True``, ``graphseam unwrap --triangulate``, writes the triangles
instead; a polygon whose triangles disagree on a corner's UV is always written as its triangles). Face corners
share one ``vt`` entry exactly when they share a vertex and a UV value, so the map is split exactly at the seams:
loading the file back with ``core.io.load_mesh`` gives the same polygons, the same seams
(``UnwrapResult.seams_used``) and the same shells. glTF has triangles only, so it always gets the triangles.
"""

from __future__ import annotations

from pathlib import Path

import numpy as np

from core.errors import GraphSeamError, MeshError
from core.io.atomic import atomic_write_json
from core.mesh import Mesh
from core.versioned import json_ready

EXPORT_SUFFIXES = (".obj", ".glb", ".gltf")


def check_export_path(path: str | Path) -> Path:
    """``path`` if its suffix names an export format, else a clear error (checked before anything is written)."""
    path = Path(path)
    if path.suffix.lower() not in EXPORT_SUFFIXES:
        raise GraphSeamError(f"{path}: cannot export a UV map to {path.suffix or 'a suffix-less file'} "
                             f"(use one of {', '.join(EXPORT_SUFFIXES)})")
    return path


def export_uv_map(path: str | Path, mesh: Mesh, result, triangulate: bool = False) -> None:
    """Write ``mesh`` with ``result.corner_uvs`` (an :class:`~core.uv.unwrap.UnwrapResult`) to ``path`` atomically;
    the suffix picks the format (``.obj``, ``.glb``, ``.gltf``). An OBJ keeps the mesh's polygons unless
    ``triangulate``; glTF is always triangles."""
    path = Path(path)
    corner_uvs = np.asarray(result.corner_uvs, dtype=np.float64)
    if corner_uvs.shape != (mesh.n_faces, 3, 2):
        raise GraphSeamError(f"{path}: the UV map has shape {corner_uvs.shape}, expected ({mesh.n_faces}, 3, 2)")
    if not np.isfinite(corner_uvs).all():
        raise GraphSeamError(f"{path}: refusing to write a UV map with NaN or infinite values")
    suffix = path.suffix.lower()
    if suffix == ".obj":
        from core.io.obj import write_obj
        write_obj(path, mesh, corner_uvs, polygons=not triangulate)
    elif suffix in (".glb", ".gltf"):
        from core.io.gltf import write_gltf
        write_gltf(path, mesh, corner_uvs)
    else:
        raise MeshError(path, f"cannot export a UV map to {suffix or 'a suffix-less file'} "
                              f"(use one of {', '.join(EXPORT_SUFFIXES)})")


def write_report(path: str | Path, report: dict) -> None:
    """Write an unwrap report (or any dict of figures) as JSON, atomically."""
    atomic_write_json(path, json_ready(report))

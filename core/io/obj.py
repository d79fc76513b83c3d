"""Wavefront OBJ reading and writing: the one OBJ reader and writer of GraphSeam.

Reading keeps what a labelled mesh needs: positions, face-corner UVs (``vt``), and face groups (``g``, or ``o``
when a file has no groups). The text is taken as real exporters write it (a UTF-8 byte order mark, ``\\``
continuations, ``#`` comments at the end of any line: :mod:`core.io.obj_text`) and parsed with numpy over the whole
text (:mod:`core.io.obj_fast`), or line by line for anything unusual, which also words every error. Quads are split
along their shorter diagonal and n-gons fanned, with no new vertices and no diagonal that is already an edge; the
added diagonals are remembered so they are never taken for seams (:mod:`core.io.polygons`). Unreferenced vertices
are dropped.

Writing (:func:`mesh_obj_text`, :func:`write_obj`, in :mod:`core.io.obj_write`) welds face corners into one ``vt``
entry exactly when they share a vertex and a UV value, so the seams read back the same, and can put the split
polygons back.
"""

from __future__ import annotations

from pathlib import Path

import numpy as np

from core.errors import MeshError
from core.io.files import read_mesh_bytes
from core.io.obj_fast import NotFast, parse_fast
from core.io.obj_text import ObjDocument, echo, parse_lines, prepare_text
from core.io.obj_write import corner_uvs_to_indexed, mesh_obj_text, obj_text, polygon_corners, write_obj
from core.io.polygons import triangulate_flat
from core.mesh import Mesh

__all__ = ["read_obj", "parse_obj", "write_obj", "mesh_obj_text", "obj_text", "corner_uvs_to_indexed",
           "polygon_corners"]


def parse_obj(path: str | Path, raw: bytes) -> ObjDocument:
    """The polygons, positions, UVs and groups of an OBJ file's bytes ``raw`` (``path`` names it in errors)."""
    path = Path(path)
    if b"\x00" in raw[:4096]:
        raise MeshError(path, "not a text OBJ file (binary data)")
    text = prepare_text(raw)
    try:
        return parse_fast(text)
    except NotFast:
        return parse_lines(path, text)


def read_obj(path: str | Path, group: str | None = None) -> Mesh:
    """Read an OBJ file as a triangle :class:`Mesh`.

    Args:
        path: the ``.obj`` file.
        group: keep only faces of this group (``g`` name), e.g. MakeHuman's ``body``.

    Raises:
        MeshError: unreadable file, malformed lines, bad indices, no faces, non-finite coordinates, or an
            unknown group.
    """
    path = Path(path)
    doc = parse_obj(path, read_mesh_bytes(path, allow_empty=True))
    if not doc.n_polygons:
        what = (f"no faces (the file has {len(doc.positions)} vertices but no f lines)" if len(doc.positions)
                else "no vertices or faces (empty or not an OBJ file)")
        raise MeshError(path, what)
    corner_v, corner_t, poly_start, poly_group = doc.corner_v, doc.corner_t, doc.poly_start, doc.poly_group
    group_names = doc.group_names
    if group is not None:
        if group not in group_names:
            shown = ", ".join(g if len(g) <= 40 else g[:40] + "..." for g in group_names[:20])
            raise MeshError(path, f"no group named {echo(group, 60)}; groups are: {shown}")
        keep = doc.poly_group == group_names.index(group)
        sizes = np.diff(poly_start)
        corners = np.repeat(keep, sizes)
        corner_v, corner_t = corner_v[corners], corner_t[corners]
        poly_start = np.r_[0, np.cumsum(sizes[keep])]
        poly_group = np.zeros(int(keep.sum()), dtype=np.int32)
        group_names = [group]
    return triangulate_flat(path, doc.positions, doc.texcoords, corner_v,
                            corner_t if (corner_t >= 0).any() else None, poly_start, poly_group, group_names)

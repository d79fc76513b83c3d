"""Writing OBJ: GraphSeam's one OBJ writer.

Face corners share one ``vt`` entry exactly when they have the same vertex and the same UV value, so the seams
read back the same. With ``polygons=True`` the polygons a reader split are written back as the file had them
(quads and n-gons, :func:`core.io.polygons.mesh_polygons`), each with its corners' UVs; a polygon whose triangles
disagree on a corner's UV (a cut through its diagonal, which a UV map should never have) is written as its
triangles instead, so the UV map is never changed to keep a polygon.
"""

from __future__ import annotations

from pathlib import Path

import numpy as np

from core.io.atomic import atomic_write_text
from core.io.polygons import mesh_polygons, within
from core.mesh import Mesh


def _rows(fmt: str, values: np.ndarray) -> list[str]:
    """``fmt`` (one line's format) filled with each row of ``values``, as one block of text (``[]`` for none)."""
    if not len(values):
        return []
    return ["\n".join([fmt] * len(values)) % tuple(values.reshape(-1).tolist())]


def _obj_head(vertices: np.ndarray, uvs: np.ndarray | None, group: str | None, header: str) -> list[str]:
    """The text before the faces, in blocks: ``header`` as comments, ``v`` lines, ``vt`` lines and the ``g``
    line."""
    out = [f"# {line}" for line in header.splitlines()] if header else []
    out += _rows("v %.9g %.9g %.9g", np.asarray(vertices, dtype=np.float64))
    if uvs is not None:
        out += _rows("vt %.9g %.9g", np.asarray(uvs, dtype=np.float64))
    if group:
        out.append(f"g {group}")
    return out


def _face_lines(corner_v: np.ndarray, corner_t: np.ndarray | None, start: np.ndarray) -> list[str]:
    """The ``f`` lines of the polygons (``corner_v[start[p]:start[p+1]]``, 0-based; ``vt`` indices ``corner_t`` or
    none), in polygon order, in blocks; polygons of one size are formatted together."""
    sizes = np.diff(start)
    groups = []
    for n in np.unique(sizes).tolist():
        polys = np.flatnonzero(sizes == n)
        at = start[polys][:, None] + np.arange(n)
        if corner_t is None:
            fmt, rows = "f " + " ".join(["%d"] * n), corner_v[at] + 1
        else:
            fmt = "f " + " ".join(["%d/%d"] * n)
            rows = np.empty((len(polys), 2 * n), dtype=np.int64)
            rows[:, 0::2], rows[:, 1::2] = corner_v[at] + 1, corner_t[at] + 1
        groups.append((polys, fmt, rows))
    if len(groups) == 1:
        return _rows(groups[0][1], groups[0][2])
    out = np.empty(len(sizes), dtype=object)
    for polys, fmt, rows in groups:
        out[polys] = [fmt % tuple(r) for r in rows.tolist()]
    return out.tolist()


def obj_text(vertices: np.ndarray, faces: np.ndarray, uvs: np.ndarray | None = None,
             face_uvs: np.ndarray | None = None, group: str | None = None, header: str = "") -> str:
    """OBJ text for ``vertices (V,3)``, ``faces (F,3)`` and optional ``uvs (T,2)`` with ``face_uvs (F,3)``."""
    faces = np.asarray(faces, dtype=np.int64).reshape(-1, 3)
    t = None if uvs is None or face_uvs is None else np.asarray(face_uvs, dtype=np.int64).reshape(-1)
    out = _obj_head(vertices, uvs if t is not None else None, group, header)
    out += _face_lines(faces.reshape(-1), t, np.arange(0, 3 * len(faces) + 1, 3))
    return "\n".join(out) + "\n"


def mesh_obj_text(mesh: Mesh, corner_uvs: np.ndarray | None = None, group: str | None = None, header: str = "",
                  quads: bool = False, polygons: bool = False) -> str:
    """OBJ text of ``mesh``: ``vt`` from ``corner_uvs (F,3,2)`` (default: the mesh's own; none when both are None,
    see :func:`corner_uvs_to_indexed`), a ``g group`` line when ``group`` is given, ``header`` as comments.

    ``polygons=True`` (or ``quads=True``, its older name) writes the polygons the reader split (quads and n-gons)
    back as polygons, each where its first triangle was; otherwise the faces are the mesh's triangles.
    """
    corner_uvs = mesh.corner_uvs if corner_uvs is None else corner_uvs
    uvs = face_uvs = None
    if corner_uvs is not None:
        uvs, face_uvs = corner_uvs_to_indexed(np.asarray(corner_uvs, dtype=np.float64), mesh.faces)
    if not (polygons or quads) or not mesh.diagonal_corners.any():
        return obj_text(mesh.vertices, mesh.faces, uvs, face_uvs, group=group, header=header)
    corner_v, corner_t, start = polygon_corners(mesh, face_uvs)
    lines = _obj_head(mesh.vertices, uvs, group, header) + _face_lines(corner_v, corner_t, start)
    return "\n".join(lines) + "\n"


def polygon_corners(mesh: Mesh, face_uvs: np.ndarray | None):
    """``(corner vertices, corner vt indices or None, polygon start)`` of the polygons to write: those of
    :func:`~core.io.polygons.mesh_polygons`, except that a polygon whose triangles give one of its vertices two
    ``vt`` entries is replaced by its triangles (at the same place in the face order)."""
    face_poly, corner_v, start = mesh_polygons(mesh)
    if face_uvs is None:
        return corner_v, None, start
    nv = max(mesh.n_vertices, 1)
    key = np.repeat(face_poly, 3) * nv + mesh.faces.reshape(-1)
    vt_of_faces = np.asarray(face_uvs, dtype=np.int64).reshape(-1, 3)
    vt = vt_of_faces.reshape(-1)
    order = np.lexsort((vt, key))
    key, vt = key[order], vt[order]
    split = np.zeros(len(start) - 1, dtype=bool)
    clash = (key[1:] == key[:-1]) & (vt[1:] != vt[:-1])
    split[key[1:][clash] // nv] = True
    corner_t = vt[np.searchsorted(key, np.repeat(np.arange(len(start) - 1), np.diff(start)) * nv + corner_v)]
    if not split.any():
        return corner_v, corner_t, start
    # The split polygons' triangles take their place: polygon p's slot holds its faces, in face order.
    sizes = np.diff(start)
    keep = ~split
    faces_of = np.flatnonzero(split[face_poly])
    kept = np.flatnonzero(keep)
    order = np.lexsort((np.r_[np.full(len(kept), -1), faces_of], np.r_[kept, face_poly[faces_of]]))
    all_v = np.concatenate([corner_v[np.repeat(keep, sizes)], mesh.faces[faces_of].reshape(-1)])
    all_t = np.concatenate([corner_t[np.repeat(keep, sizes)], vt_of_faces[faces_of].reshape(-1)])
    new_sizes = np.r_[sizes[keep], np.full(len(faces_of), 3)].astype(np.int64)
    out_sizes = new_sizes[order]
    take = np.repeat((np.cumsum(new_sizes) - new_sizes)[order], out_sizes) + within(out_sizes)
    return all_v[take], all_t[take], np.r_[0, np.cumsum(out_sizes)]


def corner_uvs_to_indexed(corner_uvs: np.ndarray, faces: np.ndarray, tol: float = 0.0):
    """Weld face-corner UVs ``(F,3,2)`` into a ``vt`` table: corners share an entry when they have the same
    vertex and the same UV value. Returns ``(uvs (T,2), face_uvs (F,3))``, the table sorted by vertex and UV."""
    flat = np.asarray(corner_uvs, dtype=np.float64).reshape(-1, 2)
    key_uv = np.round(flat / tol).astype(np.int64) if tol > 0 else flat
    vertex = np.asarray(faces).reshape(-1)
    order = np.lexsort((key_uv[:, 1], key_uv[:, 0], vertex))
    v, k = vertex[order], key_uv[order]
    new = np.ones(len(order), dtype=bool)
    new[1:] = (v[1:] != v[:-1]) | (k[1:, 0] != k[:-1, 0]) | (k[1:, 1] != k[:-1, 1])
    inverse = np.empty(len(order), dtype=np.int64)
    inverse[order] = np.cumsum(new) - 1
    return flat[order[new]], inverse.reshape(-1, 3)


def write_obj(path: str | Path, mesh: Mesh, corner_uvs: np.ndarray | None = None, group: str | None = None,
              header: str = "written by GraphSeam", quads: bool = False, polygons: bool = False) -> None:
    """Write ``mesh`` to OBJ atomically, with ``vt`` from ``corner_uvs`` (default: the mesh's own): the text of
    :func:`mesh_obj_text` (triangles, or with ``polygons`` the polygons the reader split)."""
    atomic_write_text(path, mesh_obj_text(mesh, corner_uvs, group=group, header=header, quads=quads,
                                          polygons=polygons))

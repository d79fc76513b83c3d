"""The files of the Blender add-on's protocol (``docs/blender.md``): the exchange mesh it writes, the result GraphSeam
writes back, and the mapping between Blender's polygons and GraphSeam's triangles.

The add-on writes Blender's own mesh data, in Blender's vertex and polygon order (it never goes through an
importer, which may reorder or split vertices). Here the polygons become a triangle :class:`~core.mesh.Mesh` with
the triangulation every GraphSeam loader uses (:func:`core.io.polygons.triangulate_polygons`), and results go back
keyed by Blender vertex indices (seams as vertex pairs) and Blender polygon corners (UVs, in loop order).
"""

from __future__ import annotations

import json
from dataclasses import dataclass
from pathlib import Path

import numpy as np

from core.errors import MeshError
from core.mesh import Mesh, edge_ids

PROTOCOL = "graphseam-blender"
VERSION = 1
"""Protocol version: bumped when a field changes meaning. The add-on sends it; a mismatch is refused with a line
telling which side to update (graphseam_blender/protocol.py holds the add-on's copy)."""


@dataclass(frozen=True, eq=False)
class Exchange:
    """An exchange mesh read back: the triangle mesh and how it maps onto Blender's data.

    Attributes:
        mesh: the triangulated mesh (vertices no polygon uses are dropped, as every loader does).
        blender_vertex: ``(mesh.n_vertices,)`` Blender vertex index of each mesh vertex.
        polygon_sizes: ``(P,)`` corners of each Blender polygon.
        polygon_vertices: ``(L,)`` Blender vertex of each polygon corner (loop), polygon after polygon.
        triangle_polygon: ``(F,)`` the Blender polygon each triangle came from.
        seams: ``(E,)`` bool the Blender seams the file carried, over the canonical edges.
        n_blender_vertices: vertices the file listed.
        unmatched_seams: seam pairs that are no edge of a polygon (loose edges): ignored.
    """

    mesh: Mesh
    blender_vertex: np.ndarray
    polygon_sizes: np.ndarray
    polygon_vertices: np.ndarray
    triangle_polygon: np.ndarray
    seams: np.ndarray
    n_blender_vertices: int
    unmatched_seams: int

    def pairs(self, edges: np.ndarray) -> list[int]:
        """Canonical edge ids (or an ``(E,)`` bool mask) as a flat list of sorted Blender vertex pairs."""
        edges = np.asarray(edges)
        ids = np.flatnonzero(edges) if edges.dtype == bool else edges.astype(np.int64)
        pairs = np.sort(self.blender_vertex[self.mesh.edges[ids]], axis=1)
        pairs = pairs[np.lexsort((pairs[:, 1], pairs[:, 0]))]
        return pairs.reshape(-1).tolist()

    def polygon_values(self, per_triangle: np.ndarray) -> np.ndarray:
        """A per-triangle value (e.g. a shell id) per Blender polygon, taken from its first triangle."""
        first = np.r_[0, np.cumsum(self.polygon_sizes - 2)[:-1]]
        return np.asarray(per_triangle)[first]

    def corner_values(self, corner_uvs: np.ndarray) -> tuple[np.ndarray, int]:
        """Triangle-corner UVs ``(F,3,2)`` per Blender polygon corner ``(L,2)``, and how many polygons cannot
        hold their triangles' UVs (a cut the unwrap added through a triangulation diagonal: such a polygon takes
        the UVs of whichever triangle comes last at each corner)."""
        n_v = self.n_blender_vertices
        corner_polygon = np.repeat(np.arange(len(self.polygon_sizes)), self.polygon_sizes)
        loop_keys = corner_polygon * n_v + self.polygon_vertices
        order = np.argsort(loop_keys, kind="stable")
        tri_keys = (np.repeat(self.triangle_polygon, 3) * n_v
                    + self.blender_vertex[self.mesh.faces.reshape(-1)])
        loop = order[np.searchsorted(loop_keys[order], tri_keys)]
        flat = np.asarray(corner_uvs, dtype=np.float64).reshape(-1, 2)
        out = np.zeros((len(self.polygon_vertices), 2))
        out[loop] = flat
        differs = np.abs(out[loop] - flat).max(axis=1) > 1e-9
        return out, int(len(np.unique(corner_polygon[loop[differs]])))


def _array(doc: dict, key: str, dtype, path, required: bool = True) -> np.ndarray:
    value = doc.get(key)
    if value is None and not required:
        return np.zeros(0, dtype=dtype)
    if not isinstance(value, list):
        raise MeshError(path, f"exchange field {key!r} must be a list")
    try:
        return np.asarray(value, dtype=dtype).reshape(-1)
    except (TypeError, ValueError):
        raise MeshError(path, f"exchange field {key!r} must be a flat list of numbers") from None


def check_header(doc, path, kind: str) -> None:
    """Refuse anything but this protocol's ``kind`` document at this version, naming which side to update."""
    if not isinstance(doc, dict) or doc.get("protocol") != PROTOCOL:
        raise MeshError(path, f"not a {PROTOCOL} exchange file")
    version = doc.get("version")
    if version != VERSION:
        newer = "the Blender add-on" if isinstance(version, int) and version < VERSION else "graphseam"
        raise MeshError(path, f"{PROTOCOL} protocol version {version!r}, but this graphseam speaks {VERSION}: "
                              f"update {newer} so that both match")
    if doc.get("kind") != kind:
        raise MeshError(path, f"expected a {kind!r} document, got {doc.get('kind')!r}")


def read_exchange(path: str | Path) -> Exchange:
    """The exchange mesh at ``path`` (JSON, see ``docs/blender.md``). Raises :class:`MeshError` naming the file
    and the problem for anything malformed."""
    from core.io.polygons import triangulate_polygons
    from core.io.validate import validate_mesh

    path = Path(path)
    try:
        doc = json.loads(path.read_text(encoding="utf-8"))
    except FileNotFoundError:
        raise MeshError(path, "file not found") from None
    except (OSError, UnicodeDecodeError, ValueError) as exc:
        raise MeshError(path, f"not a readable JSON exchange file ({exc})") from None
    check_header(doc, path, "mesh")
    positions = _array(doc, "vertices", np.float64, path)
    sizes = _array(doc, "polygon_sizes", np.int64, path)
    corners = _array(doc, "polygon_vertices", np.int64, path)
    seam_pairs = _array(doc, "seams", np.int64, path, required=False)
    _check_shapes(path, positions, sizes, corners, seam_pairs)
    n_v = len(positions) // 3
    starts = np.r_[0, np.cumsum(sizes)[:-1]]
    polys = [corners[s:s + n].tolist() for s, n in zip(starts.tolist(), sizes.tolist())]
    name = str(doc.get("name") or path.stem)
    mesh = triangulate_polygons(name, positions.reshape(-1, 3), np.zeros((0, 2)), polys, [None] * len(polys),
                                [0] * len(polys), (name,))
    mesh = validate_mesh(mesh, name, drop_duplicates=False)
    triangle_polygon = np.repeat(np.arange(len(sizes)), sizes - 2)
    if len(triangle_polygon) != mesh.n_faces:
        raise MeshError(path, "a polygon repeats a vertex (run Mesh > Clean Up > Merge by Distance in Blender)")
    blender_vertex = np.asarray(mesh.metadata["source_vertex_ids"], dtype=np.int64)
    seams, unmatched = _seam_mask(mesh, blender_vertex, n_v, seam_pairs.reshape(-1, 2))
    return Exchange(mesh, blender_vertex, sizes, corners, triangle_polygon, seams, n_v, unmatched)


def _check_shapes(path, positions, sizes, corners, seam_pairs) -> None:
    if len(positions) % 3:
        raise MeshError(path, "'vertices' must hold three coordinates per vertex")
    n_v = len(positions) // 3
    if not len(sizes):
        raise MeshError(path, "the mesh has no polygons")
    if sizes.min() < 3:
        raise MeshError(path, f"polygon {int(np.argmin(sizes))} has {int(sizes.min())} corners (at least 3)")
    if int(sizes.sum()) != len(corners):
        raise MeshError(path, f"'polygon_sizes' add up to {int(sizes.sum())} corners, 'polygon_vertices' has "
                              f"{len(corners)}")
    for what, ids in (("polygon_vertices", corners), ("seams", seam_pairs)):
        if len(ids) and (ids.min() < 0 or ids.max() >= n_v):
            raise MeshError(path, f"'{what}' holds a vertex index outside 0..{n_v - 1}")
    if len(seam_pairs) % 2:
        raise MeshError(path, "'seams' must hold vertex pairs")
    if not np.isfinite(positions).all():
        raise MeshError(path, "vertex positions contain NaN or infinite values")


def _seam_mask(mesh: Mesh, blender_vertex: np.ndarray, n_v: int, pairs: np.ndarray) -> tuple[np.ndarray, int]:
    """``(E,)`` bool of the seam vertex pairs (Blender indices), and how many pairs are no polygon edge."""
    seams = np.zeros(mesh.n_edges, dtype=bool)
    if not len(pairs):
        return seams, 0
    to_mesh = np.full(n_v, -1, dtype=np.int64)
    to_mesh[blender_vertex] = np.arange(len(blender_vertex))
    local = to_mesh[pairs]
    ids = np.full(len(pairs), -1, dtype=np.int64)
    known = (local >= 0).all(axis=1)
    ids[known] = edge_ids(mesh, local[known])
    hit = ids >= 0
    # A triangulation diagonal is no Blender edge: a pair that only matches one is a loose edge of Blender's.
    hit[hit] &= ~mesh.diagonal_edges[ids[hit]]
    seams[ids[hit]] = True
    return seams, int((~hit).sum())


def result_document(command: str, exchange: Exchange | None, **fields) -> dict:
    """The result a command writes: the header, the mesh's counts, then ``fields``."""
    import core

    doc = {"protocol": PROTOCOL, "version": VERSION, "kind": "result", "command": command, "graphseam": core.__version__}
    if exchange is not None:
        mesh = exchange.mesh
        doc["mesh"] = {"vertices": exchange.n_blender_vertices, "used_vertices": mesh.n_vertices,
                       "polygons": len(exchange.polygon_sizes), "triangles": mesh.n_faces,
                       "polygon_edges": mesh.n_polygon_edges}
    doc.update(fields)
    return doc


BULK_FIELDS = ("seams", "added_cuts", "polygon_shell", "corner_uvs")
"""Result fields that are long flat lists of plain, finite numbers already (``ndarray.tolist()``)."""


def write_result(path: str | Path, doc: dict) -> None:
    """Write a result document atomically and compactly (it carries numbers per corner), non-finite figures as
    null."""
    from core.io.atomic import atomic_write_text
    from core.versioned import json_ready

    ready = {k: v if k in BULK_FIELDS else json_ready(v) for k, v in doc.items()}
    atomic_write_text(path, json.dumps(ready, separators=(",", ":")) + "\n")

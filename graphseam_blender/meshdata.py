"""Reading and writing Blender mesh data for GraphSeam (bpy; the conversions themselves are in :mod:`.mapping`).

Everything is read from and written to the object's own mesh data in object mode, in Blender's vertex, edge and
polygon order, with ``foreach_get`` / ``foreach_set``: the add-on never re-imports or rebuilds the mesh, so vertex
and edge order stay exactly as they were.
"""

from __future__ import annotations

import contextlib
from array import array

import bpy

from . import mapping, protocol


@contextlib.contextmanager
def object_mode(context):
    """Object mode while the block runs (edit-mode changes are flushed to the mesh first), then the mode before."""
    obj = context.view_layer.objects.active
    mode = obj.mode if obj is not None else "OBJECT"
    if mode != "OBJECT":
        bpy.ops.object.mode_set(mode="OBJECT")
    try:
        yield obj
    finally:
        if mode != "OBJECT" and context.view_layer.objects.active is obj:
            bpy.ops.object.mode_set(mode=mode)


def _ints(collection, attribute: str, per_item: int = 1) -> list:
    values = array("i", [0]) * (len(collection) * per_item)
    collection.foreach_get(attribute, values)
    return values.tolist()


def _bools(collection, attribute: str) -> list:
    values = [False] * len(collection)
    collection.foreach_get(attribute, values)
    return values


def edge_vertices(mesh) -> list:
    """Flat ``[a0, b0, a1, b1, ...]`` vertex pairs of ``mesh.edges``, in Blender's edge order."""
    return _ints(mesh.edges, "vertices", 2)


def polygon_corners(mesh) -> tuple:
    """``(polygon_sizes, corner_loops)``: corner counts in polygon order and each corner's loop index."""
    sizes = _ints(mesh.polygons, "loop_total")
    starts = _ints(mesh.polygons, "loop_start")
    return sizes, mapping.corner_order(starts, sizes)


def polygon_corner_vertices(mesh) -> tuple:
    """``(polygon_sizes, corner_vertices)``: corner counts in polygon order and each corner's vertex."""
    sizes, loops = polygon_corners(mesh)
    loop_vertex = _ints(mesh.loops, "vertex_index")
    return sizes, [loop_vertex[i] for i in loops]


def mesh_document(obj) -> dict:
    """The exchange document of ``obj``'s mesh (object space, Blender's order, its current seams)."""
    mesh = obj.data
    co = array("f", [0.0]) * (3 * len(mesh.vertices))
    mesh.vertices.foreach_get("co", co)
    sizes, corners = polygon_corner_vertices(mesh)
    seams = mapping.seam_pairs(edge_vertices(mesh), _bools(mesh.edges, "use_seam"))
    return protocol.mesh_document(obj.name, co.tolist(), sizes, corners, seams)


def seam_edges(mesh) -> list:
    """The indices of the edges marked as seams."""
    return [i for i, flag in enumerate(_bools(mesh.edges, "use_seam")) if flag]


def set_seams(mesh, pairs) -> tuple:
    """Mark exactly the edges of the flat vertex ``pairs`` as seams (all others cleared). Returns
    ``(seam edges, pairs that are no edge)``."""
    flags, unmatched = mapping.seam_flags(edge_vertices(mesh), pairs)
    mesh.edges.foreach_set("use_seam", flags)
    mesh.update()
    return sum(flags), unmatched


def uv_layer(mesh, create: bool = True):
    """The active UV map (a new ``UVMap`` when the mesh has none and ``create``)."""
    layer = mesh.uv_layers.active
    if layer is None and create:
        layer = mesh.uv_layers.new(name="UVMap")
        mesh.uv_layers.active = layer
    return layer


def set_corner_uvs(mesh, corner_uvs) -> str:
    """Write flat per-corner UVs (exchange corner order) into the active UV map; returns its name."""
    layer = uv_layer(mesh)
    _, loops = polygon_corners(mesh)
    values = array("f", [0.0]) * (2 * len(mesh.loops))
    for corner, loop in enumerate(loops):
        values[2 * loop] = corner_uvs[2 * corner]
        values[2 * loop + 1] = corner_uvs[2 * corner + 1]
    layer.data.foreach_set("uv", values)
    mesh.update()
    return layer.name


def corner_uvs(mesh) -> list:
    """Flat per-corner UVs of the active UV map, in exchange corner order (empty when there is none)."""
    layer = uv_layer(mesh, create=False)
    if layer is None:
        return []
    values = array("f", [0.0]) * (2 * len(mesh.loops))
    layer.data.foreach_get("uv", values)
    _, loops = polygon_corners(mesh)
    return [x for loop in loops for x in (values[2 * loop], values[2 * loop + 1])]


def blender_unwrap(context, obj, method: str = "ANGLE_BASED", margin: float = 0.001) -> str:
    """Blender's own unwrap of the marked seams into the active UV map, over every face (the selection is kept)."""
    mesh = obj.data
    uv_layer(mesh)
    selected = {name: _bools(getattr(mesh, name), "select") for name in ("vertices", "edges", "polygons")}
    hidden = {name: _bools(getattr(mesh, name), "hide") for name in ("vertices", "edges", "polygons")}
    for name in selected:
        getattr(mesh, name).foreach_set("hide", [False] * len(getattr(mesh, name)))
    bpy.ops.object.mode_set(mode="EDIT")
    try:
        bpy.ops.mesh.select_all(action="SELECT")
        bpy.ops.uv.unwrap(method=method, margin=margin)
    finally:
        bpy.ops.object.mode_set(mode="OBJECT")
    for name, flags in selected.items():
        getattr(mesh, name).foreach_set("select", flags)
        getattr(mesh, name).foreach_set("hide", hidden[name])
    mesh.update()
    return mesh.uv_layers.active.name

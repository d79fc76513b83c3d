"""Reading glTF 2.0 / 1.0 meshes (``.gltf`` with its buffers, ``.glb``): see :mod:`core.io.gltf` for the rules.

Every triangle primitive (modes 4, 5, 6) of every mesh instance is placed with its node's world transform, the
vertices glTF splits at UV and normal seams are welded back (:func:`core.io.polygons.weld_positions`), and each
instance becomes one face group. The container and accessors are :mod:`core.io.gltf_document`.
"""

from __future__ import annotations

from pathlib import Path

import numpy as np

from core.errors import MeshError, warn_repair
from core.io.files import read_mesh_bytes
from core.io.gltf_document import GltfDocument, parse_container
from core.io.polygons import weld_positions
from core.mesh import Mesh

_UNSUPPORTED_EXTENSIONS = ("KHR_draco_mesh_compression", "EXT_meshopt_compression", "KHR_meshopt_compression")


def _node_matrix(node: dict) -> np.ndarray:
    """Local 4x4 transform of a node (``matrix`` is column-major; else translation * rotation * scale)."""
    if "matrix" in node:
        return np.asarray(node["matrix"], dtype=np.float64).reshape(4, 4).T
    m = np.eye(4)
    x, y, z, w = (float(c) for c in node.get("rotation", (0, 0, 0, 1)))
    r = np.array([[1 - 2 * (y * y + z * z), 2 * (x * y - z * w), 2 * (x * z + y * w)],
                  [2 * (x * y + z * w), 1 - 2 * (x * x + z * z), 2 * (y * z - x * w)],
                  [2 * (x * z - y * w), 2 * (y * z + x * w), 1 - 2 * (x * x + y * y)]])
    m[:3, :3] = r * np.asarray(node.get("scale", (1, 1, 1)), dtype=np.float64)[None, :]
    m[:3, 3] = np.asarray(node.get("translation", (0, 0, 0)), dtype=np.float64)
    return m


def _mesh_instances(d: GltfDocument) -> list[tuple[object, np.ndarray, str]]:
    """``(mesh ref, world matrix, group name)`` for every placed mesh, in scene order; unplaced meshes last."""
    scenes = d.doc.get("scenes")
    scene_ref = d.doc.get("scene")
    if scenes:
        if scene_ref is None:
            scene_ref = 0 if isinstance(scenes, list) else next(iter(scenes))
        roots = list(d.item("scenes", scene_ref).get("nodes", []))
    else:
        children = {c for ref in d.refs("nodes") for c in d.item("nodes", ref).get("children", [])}
        roots = [ref for ref in d.refs("nodes") if ref not in children]
    out = []
    stack = [(ref, np.eye(4), ()) for ref in reversed(roots)]
    while stack:
        ref, parent, ancestors = stack.pop()
        if ref in ancestors:
            raise d.error(f"node {ref!r} is its own ancestor (cyclic node hierarchy)")
        if len(ancestors) > 256:
            raise d.error("node hierarchy deeper than 256 levels")
        node = d.item("nodes", ref)
        world = parent @ _node_matrix(node)
        mesh_refs = [node["mesh"]] if "mesh" in node else list(node.get("meshes", []))
        for m in mesh_refs:
            # Skinned meshes are defined in bind pose: the spec says to ignore the node's own transform.
            matrix = np.eye(4) if "skin" in node else world
            name = node.get("name") or d.item("meshes", m).get("name") or f"mesh{m}"
            out.append((m, matrix, str(name)))
        for c in reversed(node.get("children", [])):
            stack.append((c, world, ancestors + (ref,)))
    placed = {m for m, _, _ in out}
    for m in d.refs("meshes"):
        if m not in placed:
            out.append((m, np.eye(4), str(d.item("meshes", m).get("name") or f"mesh{m}")))
    return out


def _primitive_triangles(d: GltfDocument, mesh_ref, k: int, prim: dict):
    """``(positions (n,3), triangles (T,3), uvs (n,2) | None)`` of one primitive, or None when not triangles."""
    mode = prim.get("mode", 4)
    if mode not in (4, 5, 6):
        return None
    where = f"mesh {mesh_ref!r} primitive {k}"
    attrs = prim.get("attributes") or {}
    if "POSITION" not in attrs:
        raise d.error(f"{where} has no POSITION attribute")
    pos = d.accessor(attrs["POSITION"], f"{where} POSITION").astype(np.float64)
    if pos.shape[1] != 3:
        raise d.error(f"{where} POSITION must be VEC3, got {pos.shape[1]} components")
    if "indices" in prim and prim["indices"] is not None:
        idx = d.accessor(prim["indices"], f"{where} indices").astype(np.int64).ravel()
    else:
        idx = np.arange(len(pos), dtype=np.int64)
    if mode == 4:
        if len(idx) % 3:
            raise d.error(f"{where}: {len(idx)} indices is not a whole number of triangles")
        tris = idx.reshape(-1, 3)
    elif len(idx) < 3:
        tris = np.zeros((0, 3), dtype=np.int64)
    elif mode == 5:  # strip: every other triangle flips to keep the winding
        i = np.arange(len(idx) - 2)
        tris = np.stack([idx[i], idx[i + 1 + (i % 2)], idx[i + 2 - (i % 2)]], axis=1)
    else:  # fan
        i = np.arange(1, len(idx) - 1)
        tris = np.stack([np.full(len(i), idx[0]), idx[i], idx[i + 1]], axis=1)
    if len(tris) and (tris.min() < 0 or tris.max() >= len(pos)):
        raise d.error(f"{where}: vertex index {int(tris.max())} out of range (it has {len(pos)} vertices)")
    uv = None
    if "TEXCOORD_0" in attrs:
        uv = d.accessor(attrs["TEXCOORD_0"], f"{where} TEXCOORD_0").astype(np.float64)
        if uv.shape != (len(pos), 2):
            raise d.error(f"{where} TEXCOORD_0 must be VEC2 with one entry per vertex, got {uv.shape}")
        uv = np.column_stack([uv[:, 0], 1.0 - uv[:, 1]])
    return pos, tris, uv


def read_gltf(path: str | Path, group: str | None = None) -> Mesh:
    """Read a ``.gltf`` (2.0 or 1.0, external or embedded buffers) or ``.glb`` (v2, or v1 binary glTF) file.

    Args:
        path: the file.
        group: keep only the mesh instances whose node name (or mesh name) is ``group``.

    Returns a :class:`Mesh` with one face group per mesh instance, ``corner_uvs`` from ``TEXCOORD_0`` (faces of
    primitives without it are cut off as their own islands, with a warning), and metadata
    ``n_polygons`` (triangle count) and ``gltf_meshes`` (the group names in order).

    Raises:
        MeshError: unreadable or malformed file, missing buffers, bad indices, no triangles, non-finite values.
    """
    path = Path(path)
    raw = read_mesh_bytes(path)
    doc, glb_bin = parse_container(path, raw)
    d = GltfDocument(path, doc, glb_bin)
    try:
        return _read_document(d, group)
    except MeshError:
        raise
    except KeyError as exc:
        raise MeshError(path, f"malformed glTF (a required property {exc} is missing)") from None
    except (TypeError, ValueError, IndexError, AttributeError) as exc:
        raise MeshError(path, f"malformed glTF ({type(exc).__name__}: {exc})") from None


def _read_document(d: GltfDocument, group: str | None) -> Mesh:
    required = d.doc.get("extensionsRequired") or []
    bad = [e for e in required if e in _UNSUPPORTED_EXTENSIONS]
    if bad:
        raise d.error(f"uses {bad[0]} (compressed geometry), which GraphSeam cannot read; export without "
                      "compression")
    if not d.doc.get("meshes"):
        raise d.error("no meshes in this glTF file")
    instances, names = _named_instances(d, group)
    all_v, all_f, all_uv, all_g = [], [], [], []
    offset = 0
    any_uv = False
    degenerate = 0
    for gi, (m, matrix, _) in enumerate(instances):
        got = _instance_geometry(d, m, matrix, names[gi])
        if got is None:
            continue
        verts, faces, corner, has_uv, dropped = got
        any_uv |= has_uv
        degenerate += dropped
        all_v.append(verts)
        all_f.append(faces + offset)
        all_uv.append(corner)
        all_g.append(np.full(len(faces), gi, dtype=np.int32))
        offset += len(verts)

    if degenerate:
        warn_repair(d.path, f"dropped {degenerate} degenerate triangle(s) with repeated vertices")
    if not all_f or not sum(len(f) for f in all_f):
        raise d.error("no triangles (no triangle primitives, or every triangle is degenerate)")
    faces = np.concatenate(all_f)
    corner_uvs = None
    if any_uv:
        corner_uvs = np.concatenate(all_uv)
        holes = np.isnan(corner_uvs[:, 0, 0])
        if holes.any():
            # Faces without UVs are their own islands: give them values no other face has.
            corner_uvs[holes] = (-1e6 - np.flatnonzero(holes).astype(np.float64))[:, None, None]
            warn_repair(d.path, f"{int(holes.sum())} triangle(s) have no TEXCOORD_0; they are treated as cut off")
        if not np.isfinite(corner_uvs).all():
            raise d.error("texture coordinates contain NaN or infinite values")
    return Mesh(vertices=np.concatenate(all_v), faces=faces, corner_uvs=corner_uvs,
                face_group=np.concatenate(all_g), group_names=tuple(names), name=str(d.path),
                metadata={"n_polygons": len(faces), "gltf_meshes": tuple(names)})


def _named_instances(d: GltfDocument, group: str | None) -> tuple[list, list[str]]:
    """The mesh instances (see :func:`_mesh_instances`) and their unique group names (repeats get ``#2``, ``#3``
    ...), only those whose name or mesh name is ``group`` when it is given."""
    instances = _mesh_instances(d)
    names: list[str] = []
    for m, matrix, name in instances:
        base, k = name, 2
        while name in names:
            name, k = f"{base}#{k}", k + 1
        names.append(name)
    if group is not None:
        mesh_names = [str(d.item("meshes", m).get("name")) for m, _, _ in instances]
        keep = [i for i in range(len(instances)) if names[i] == group or mesh_names[i] == group]
        if not keep:
            raise d.error(f"no mesh or node named {group!r}; meshes are: {', '.join(names[:20])}")
        instances = [instances[i] for i in keep]
        names = [names[i] for i in keep]
    return instances, names


def _instance_geometry(d: GltfDocument, m, matrix: np.ndarray, name: str):
    """One placed mesh instance, welded: ``(vertices (n,3) in world space, faces (F,3), corner UVs (F,3,2) with NaN
    for faces of primitives without TEXCOORD_0, whether any face has UVs, degenerate faces dropped)``, or None
    when the mesh has no triangle primitive."""
    prims = d.item("meshes", m).get("primitives") or []
    pos_parts, tri_parts, uv_parts = [], [], []
    base = 0
    for k, prim in enumerate(prims):
        got = _primitive_triangles(d, m, k, prim)
        if got is None:
            continue
        pos, tris, uv = got
        pos_parts.append(pos)
        tri_parts.append(tris + base)
        uv_parts.append(None if uv is None else uv[tris])
        base += len(pos)
    if not tri_parts:
        return None
    pos = np.concatenate(pos_parts)
    tris = np.concatenate(tri_parts)
    if not np.isfinite(pos).all():
        raise d.error(f"mesh {name!r}: {int((~np.isfinite(pos).all(axis=1)).sum())} vertex position(s) "
                      "are NaN or infinite")
    welded, index = weld_positions(pos)
    faces = index[tris]
    corner = np.empty((len(faces), 3, 2))
    row = 0
    any_uv = False
    for part, t in zip(uv_parts, tri_parts):
        if part is None:
            corner[row:row + len(t)] = np.nan
        else:
            corner[row:row + len(t)] = part
            any_uv = True
        row += len(t)
    ok = (faces[:, 0] != faces[:, 1]) & (faces[:, 1] != faces[:, 2]) & (faces[:, 0] != faces[:, 2])
    faces, corner = faces[ok], corner[ok]
    used, faces = np.unique(faces, return_inverse=True)
    faces = faces.reshape(-1, 3)
    verts = welded[used] @ matrix[:3, :3].T + matrix[:3, 3]
    if np.linalg.det(matrix[:3, :3]) < 0:  # a mirroring transform reverses the winding
        faces = faces[:, [0, 2, 1]]
        corner = corner[:, [0, 2, 1]]
    return verts, faces, corner, any_uv, int((~ok).sum())

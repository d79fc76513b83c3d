"""glTF 2.0 / 1.0 reading (``.gltf`` with its buffers, ``.glb``) and glTF 2.0 writing.

Reading takes every triangle primitive (modes 4, 5, 6) of every mesh, places each mesh instance with its node's world
transform, and welds the vertices that glTF duplicates at UV and normal splits back into one vertex per position
(exact duplicates plus points closer than ``WELD_RELATIVE`` x the instance's bounding-box diagonal), so the mesh
topology is the connected surface and the UV seams come from UV values at shared vertices. Each mesh instance
becomes one face group, named after its node (or its mesh when the node has no name).

UV convention: ``Mesh.corner_uvs`` uses the OBJ convention (v up); glTF's ``TEXCOORD_0`` has v down, so reading
stores ``(u, 1 - v)`` and writing stores ``(u, 1 - v)`` back. Seams do not depend on it.

Not supported (clear error): Draco / meshopt compressed geometry. Morph targets are ignored (base positions);
skinned meshes are read in their bind pose (mesh-local coordinates, as the glTF spec asks).
"""

from __future__ import annotations

import base64
import json
import struct
from pathlib import Path
from urllib.parse import unquote

import numpy as np
import scipy.sparse as sp
from scipy.sparse.csgraph import connected_components
from scipy.spatial import cKDTree

from core.errors import MeshError, warn_repair
from core.mesh import Mesh
from core.io.atomic import atomic_write_bytes
from core.io.files import read_mesh_bytes

WELD_RELATIVE = 1e-7
"""Positions closer than this fraction of a mesh instance's bounding-box diagonal are welded into one vertex."""

_COMPONENT = {5120: np.int8, 5121: np.uint8, 5122: np.int16, 5123: np.uint16, 5125: np.uint32, 5126: np.float32}
_WIDTH = {"SCALAR": 1, "VEC2": 2, "VEC3": 3, "VEC4": 4, "MAT2": 4, "MAT3": 9, "MAT4": 16}
_GLB_MAGIC = b"glTF"
_CHUNK_JSON = 0x4E4F534A
_CHUNK_BIN = 0x004E4942
_SINGULAR = {"accessors": "accessor", "bufferViews": "bufferView", "buffers": "buffer", "meshes": "mesh",
             "nodes": "node", "scenes": "scene"}
_UNSUPPORTED_EXTENSIONS = ("KHR_draco_mesh_compression", "EXT_meshopt_compression", "KHR_meshopt_compression")


# ----------------------------------------------------------------------------------------------------- reading


class _Document:
    """A parsed glTF JSON document with lazy buffer access; works for 2.0 (lists) and 1.0 (dicts keyed by id)."""

    def __init__(self, path: Path, doc: dict, glb_bin: bytes | None):
        self.path = path
        self.doc = doc
        self.glb_bin = glb_bin
        self._buffers: dict = {}

    def error(self, problem: str) -> MeshError:
        return MeshError(self.path, problem)

    def item(self, kind: str, ref):
        coll = self.doc.get(kind)
        try:
            if isinstance(coll, list) and isinstance(ref, int) and not isinstance(ref, bool) and 0 <= ref < len(coll):
                return coll[ref]
            if isinstance(coll, dict) and ref in coll:
                return coll[ref]
        except TypeError:
            pass
        raise self.error(f"{_SINGULAR.get(kind, kind)} {ref!r} is referenced but does not exist")

    def refs(self, kind: str) -> list:
        coll = self.doc.get(kind) or []
        return list(range(len(coll))) if isinstance(coll, list) else list(coll)

    def buffer(self, ref) -> bytes:
        if ref in self._buffers:
            return self._buffers[ref]
        buf = self.item("buffers", ref)
        uri = buf.get("uri")
        if uri is None or ref == "binary_glTF":
            if self.glb_bin is None:
                raise self.error(f"buffer {ref!r} has no uri and the file has no binary chunk")
            data = self.glb_bin
        elif uri.startswith("data:"):
            try:
                data = base64.b64decode(uri.split(",", 1)[1], validate=False)
            except (ValueError, IndexError):
                raise self.error(f"buffer {ref!r} has a malformed data: uri") from None
        else:
            file = self.path.parent / unquote(uri)
            try:
                data = file.read_bytes()
            except OSError as exc:
                raise self.error(f"cannot read buffer file {uri!r} ({exc.strerror or exc})") from None
        length = buf.get("byteLength")
        if isinstance(length, int) and len(data) < length:
            raise self.error(f"buffer {ref!r} is truncated (byteLength {length}, only {len(data)} bytes present)")
        self._buffers[ref] = data
        return data

    def _read_view(self, view_ref, byte_offset: int, dtype, count: int, width: int, stride: int | None,
                   what: str) -> np.ndarray:
        view = self.item("bufferViews", view_ref)
        data = self.buffer(view["buffer"])
        elem = np.dtype(dtype).itemsize * width
        stride = view.get("byteStride") or stride or elem
        start = int(view.get("byteOffset", 0)) + int(byte_offset)
        view_end = int(view.get("byteOffset", 0)) + int(view.get("byteLength", len(data)))
        end = start + stride * (count - 1) + elem if count else start
        if start < 0 or end > min(view_end, len(data)):
            raise self.error(f"{what} reads past the end of its buffer (needs bytes {start}..{end}, "
                             f"buffer view holds {min(view_end, len(data))})")
        if count == 0:
            return np.zeros((0, width), dtype=dtype)
        arr = np.ndarray((count, width), dtype=np.dtype(dtype).newbyteorder("<"), buffer=data, offset=start,
                         strides=(stride, np.dtype(dtype).itemsize))
        return arr.astype(dtype)

    def accessor(self, ref, what: str) -> np.ndarray:
        """``(count, width)`` values of an accessor (normalized integers scaled to [0, 1] or [-1, 1])."""
        acc = self.item("accessors", ref)
        what = f"{what} (accessor {ref!r})"
        dtype = _COMPONENT.get(acc.get("componentType"))
        width = _WIDTH.get(acc.get("type"))
        count = acc.get("count")
        if dtype is None or width is None or not isinstance(count, int) or count < 0:
            raise self.error(f"{what} has an unknown componentType/type/count "
                             f"({acc.get('componentType')!r}, {acc.get('type')!r}, {count!r})")
        if "bufferView" in acc:
            out = self._read_view(acc["bufferView"], acc.get("byteOffset", 0), dtype, count, width,
                                  acc.get("byteStride"), what)
        else:
            out = np.zeros((count, width), dtype=dtype)
        sparse = acc.get("sparse")
        if sparse:
            n = int(sparse["count"])
            idx_dtype = _COMPONENT.get(sparse["indices"].get("componentType"))
            if idx_dtype is None:
                raise self.error(f"{what} has sparse indices of unknown componentType")
            idx = self._read_view(sparse["indices"]["bufferView"], sparse["indices"].get("byteOffset", 0),
                                  idx_dtype, n, 1, None, what).ravel().astype(np.int64)
            vals = self._read_view(sparse["values"]["bufferView"], sparse["values"].get("byteOffset", 0),
                                   dtype, n, width, None, what)
            if n and (idx.min() < 0 or idx.max() >= count):
                raise self.error(f"{what} has sparse indices out of range 0..{count - 1}")
            out = out.copy()
            out[idx] = vals
        if acc.get("normalized") and np.issubdtype(dtype, np.integer):
            info = np.iinfo(dtype)
            out = np.maximum(out.astype(np.float64) / info.max, -1.0)
        return out


def _parse_container(path: Path, raw: bytes) -> tuple[dict, bytes | None]:
    """JSON document and binary chunk of a ``.gltf`` or ``.glb`` file's bytes."""
    glb_bin = None
    if raw[:4] == _GLB_MAGIC:
        if len(raw) < 20:
            raise MeshError(path, f"truncated GLB file ({len(raw)} bytes, shorter than its header)")
        version, length = struct.unpack_from("<II", raw, 4)
        if length > len(raw):
            raise MeshError(path, f"truncated GLB file (header says {length} bytes, the file has {len(raw)})")
        if version == 2:
            pos, json_bytes = 12, None
            while pos + 8 <= length:
                chunk_len, chunk_type = struct.unpack_from("<II", raw, pos)
                body = raw[pos + 8:pos + 8 + chunk_len]
                if len(body) < chunk_len:
                    raise MeshError(path, f"truncated GLB file (a chunk at byte {pos} needs {chunk_len} bytes)")
                if chunk_type == _CHUNK_JSON and json_bytes is None:
                    json_bytes = body
                elif chunk_type == _CHUNK_BIN and glb_bin is None:
                    glb_bin = body
                pos += 8 + chunk_len
            if json_bytes is None:
                raise MeshError(path, "GLB file has no JSON chunk")
        elif version == 1:
            content_len = struct.unpack_from("<I", raw, 12)[0]
            if 20 + content_len > length:
                raise MeshError(path, "truncated GLB file (JSON content runs past the end)")
            json_bytes = raw[20:20 + content_len]
            glb_bin = raw[20 + content_len:length]
        else:
            raise MeshError(path, f"unsupported GLB version {version} (expected 1 or 2)")
    else:
        if path.suffix.lower() == ".glb":
            raise MeshError(path, "not a GLB file (missing the 'glTF' header)")
        json_bytes = raw
    try:
        doc = json.loads(json_bytes.decode("utf-8-sig"))
    except UnicodeDecodeError:
        raise MeshError(path, "not a glTF file (not UTF-8 JSON text)") from None
    except json.JSONDecodeError as exc:
        raise MeshError(path, f"not a glTF file (invalid JSON at line {exc.lineno} column {exc.colno}: "
                              f"{exc.msg})") from None
    if not isinstance(doc, dict):
        raise MeshError(path, "not a glTF file (the JSON is not an object)")
    return doc, glb_bin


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


def _mesh_instances(d: _Document) -> list[tuple[object, np.ndarray, str]]:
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


def _primitive_triangles(d: _Document, mesh_ref, k: int, prim: dict):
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


def weld_positions(positions: np.ndarray, relative_tol: float = WELD_RELATIVE) -> tuple[np.ndarray, np.ndarray]:
    """Merge equal (and nearly equal) points. ``positions (n, 3)`` -> ``(welded (m, 3), index (n,) into it)``.

    Points within ``relative_tol`` x the bounding-box diagonal are joined (transitively); each group takes the
    position of its first point, and welded points keep the order of their first appearance (so a file written by
    :func:`write_gltf` reads back with the original vertex order).
    """
    if len(positions) == 0:
        return positions.reshape(0, 3), np.zeros(0, dtype=np.int64)
    uniq, first_seen, inverse = np.unique(positions, axis=0, return_index=True, return_inverse=True)
    order = np.argsort(first_seen, kind="stable")
    rank = np.empty_like(order)
    rank[order] = np.arange(len(order))
    uniq = uniq[order]
    inverse = rank[inverse.ravel()]
    tol = relative_tol * float(np.linalg.norm(uniq.max(axis=0) - uniq.min(axis=0)))
    if tol > 0 and len(uniq) > 1:
        pairs = cKDTree(uniq).query_pairs(tol, output_type="ndarray")
        if len(pairs):
            n = len(uniq)
            graph = sp.coo_matrix((np.ones(len(pairs)), (pairs[:, 0], pairs[:, 1])), shape=(n, n))
            _, label = connected_components(graph, directed=False)
            _, first = np.unique(label, return_index=True)
            # Relabel in order of first appearance, like ``uniq``.
            order = np.argsort(first)
            rank = np.empty_like(order)
            rank[order] = np.arange(len(order))
            uniq = uniq[np.sort(first)]
            inverse = rank[label][inverse]
    return uniq, inverse.astype(np.int64)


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
    doc, glb_bin = _parse_container(path, raw)
    d = _Document(path, doc, glb_bin)
    try:
        return _read_document(d, group)
    except MeshError:
        raise
    except KeyError as exc:
        raise MeshError(path, f"malformed glTF (a required property {exc} is missing)") from None
    except (TypeError, ValueError, IndexError, AttributeError) as exc:
        raise MeshError(path, f"malformed glTF ({type(exc).__name__}: {exc})") from None


def _read_document(d: _Document, group: str | None) -> Mesh:
    required = d.doc.get("extensionsRequired") or []
    bad = [e for e in required if e in _UNSUPPORTED_EXTENSIONS]
    if bad:
        raise d.error(f"uses {bad[0]} (compressed geometry), which GraphSeam cannot read; export without "
                      "compression")
    if not d.doc.get("meshes"):
        raise d.error("no meshes in this glTF file")
    instances = _mesh_instances(d)
    names: list[str] = []
    for i, (m, matrix, name) in enumerate(instances):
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

    all_v, all_f, all_uv, all_g = [], [], [], []
    offset = 0
    any_uv = False
    missing_uv = degenerate = 0
    for gi, (m, matrix, _) in enumerate(instances):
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
            continue
        pos = np.concatenate(pos_parts)
        tris = np.concatenate(tri_parts)
        if not np.isfinite(pos).all():
            raise d.error(f"mesh {names[gi]!r}: {int((~np.isfinite(pos).all(axis=1)).sum())} vertex position(s) "
                          "are NaN or infinite")
        welded, index = weld_positions(pos)
        faces = index[tris]
        corner = np.empty((len(faces), 3, 2))
        row = 0
        for part, t in zip(uv_parts, tri_parts):
            if part is None:
                corner[row:row + len(t)] = np.nan
                missing_uv += len(t)
            else:
                corner[row:row + len(t)] = part
                any_uv = True
            row += len(t)
        ok = (faces[:, 0] != faces[:, 1]) & (faces[:, 1] != faces[:, 2]) & (faces[:, 0] != faces[:, 2])
        degenerate += int((~ok).sum())
        faces, corner = faces[ok], corner[ok]
        used, faces = np.unique(faces, return_inverse=True)
        faces = faces.reshape(-1, 3)
        verts = welded[used] @ matrix[:3, :3].T + matrix[:3, 3]
        if np.linalg.det(matrix[:3, :3]) < 0:  # a mirroring transform reverses the winding
            faces = faces[:, [0, 2, 1]]
            corner = corner[:, [0, 2, 1]]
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
    elif missing_uv:
        corner_uvs = None
    return Mesh(vertices=np.concatenate(all_v), faces=faces, corner_uvs=corner_uvs,
                face_group=np.concatenate(all_g), group_names=tuple(names), name=str(d.path),
                metadata={"n_polygons": len(faces), "gltf_meshes": tuple(names)})


# ----------------------------------------------------------------------------------------------------- writing


def split_corners(faces: np.ndarray, corner_uvs: np.ndarray | None) -> tuple[np.ndarray, np.ndarray, np.ndarray | None]:
    """Split vertices where their corners' UVs differ (exact values).

    ``faces (F,3)``, ``corner_uvs (F,3,2) | None`` -> ``(source vertex (n,), triangles (F,3) into the n output
    vertices, uvs (n,2) | None)``. Without UVs nothing is split.
    """
    faces = np.asarray(faces, dtype=np.int64)
    if corner_uvs is None:
        n = int(faces.max()) + 1 if len(faces) else 0
        return np.arange(n, dtype=np.int64), faces, None
    flat_uv = np.asarray(corner_uvs, dtype=np.float64).reshape(-1, 2)
    keys = np.column_stack([faces.reshape(-1).astype(np.float64), flat_uv])
    uniq, inverse = np.unique(keys, axis=0, return_inverse=True)
    return uniq[:, 0].astype(np.int64), inverse.ravel().reshape(-1, 3).astype(np.int64), uniq[:, 1:]


def vertex_normals(vertices: np.ndarray, faces: np.ndarray) -> np.ndarray:
    """Area-weighted unit vertex normals ``(V, 3)`` (``(0, 0, 1)`` where undefined)."""
    v = vertices[faces]
    fn = np.cross(v[:, 1] - v[:, 0], v[:, 2] - v[:, 0])
    n = np.zeros_like(vertices)
    for k in range(3):
        np.add.at(n, faces[:, k], fn)
    length = np.linalg.norm(n, axis=1)
    out = np.tile([0.0, 0.0, 1.0], (len(vertices), 1))
    ok = length > 0
    out[ok] = n[ok] / length[ok, None]
    return out


def gltf_bytes(mesh: Mesh, corner_uvs: np.ndarray | None, binary: bool, normals: bool = True,
               name: str = "mesh") -> bytes:
    """A glTF 2.0 document for ``mesh`` (one node, one triangle primitive): GLB bytes, or JSON with an embedded
    base64 buffer. Vertices are split where ``corner_uvs`` differ."""
    if not np.isfinite(mesh.vertices).all():
        raise MeshError(mesh.name, "cannot write glTF: vertex positions contain NaN or infinite values")
    if corner_uvs is not None:
        corner_uvs = np.asarray(corner_uvs, dtype=np.float64)
        if corner_uvs.shape != (mesh.n_faces, 3, 2):
            raise ValueError(f"corner_uvs must have shape ({mesh.n_faces}, 3, 2), got {corner_uvs.shape}")
        if not np.isfinite(corner_uvs).all():
            raise MeshError(mesh.name, "cannot write glTF: UVs contain NaN or infinite values")
    source, tris, uvs = split_corners(mesh.faces, corner_uvs)
    positions = mesh.vertices[source].astype(np.float32)
    blobs: list[tuple[bytes, int | None]] = [(tris.astype(np.uint32).tobytes(), 34963), (positions.tobytes(), 34962)]
    accessors = [
        {"bufferView": 0, "componentType": 5125, "count": int(tris.size), "type": "SCALAR",
         "max": [int(tris.max()) if tris.size else 0], "min": [int(tris.min()) if tris.size else 0]},
        {"bufferView": 1, "componentType": 5126, "count": len(positions), "type": "VEC3",
         "max": positions.max(axis=0).tolist(), "min": positions.min(axis=0).tolist()},
    ]
    attributes = {"POSITION": 1}
    if normals:
        nrm = vertex_normals(mesh.vertices, mesh.faces)[source].astype(np.float32)
        attributes["NORMAL"] = len(accessors)
        accessors.append({"bufferView": len(blobs), "componentType": 5126, "count": len(nrm), "type": "VEC3"})
        blobs.append((nrm.tobytes(), 34962))
    if uvs is not None:
        tex = np.column_stack([uvs[:, 0], 1.0 - uvs[:, 1]]).astype(np.float32)
        attributes["TEXCOORD_0"] = len(accessors)
        accessors.append({"bufferView": len(blobs), "componentType": 5126, "count": len(tex), "type": "VEC2"})
        blobs.append((tex.tobytes(), 34962))
    body = bytearray()
    views = []
    for data, target in blobs:
        body += b"\x00" * (-len(body) % 4)
        views.append({"buffer": 0, "byteOffset": len(body), "byteLength": len(data), "target": target})
        body += data
    body += b"\x00" * (-len(body) % 4)
    buffer = {"byteLength": len(body)}
    if not binary:
        buffer["uri"] = "data:application/octet-stream;base64," + base64.b64encode(bytes(body)).decode("ascii")
    doc = {
        "asset": {"version": "2.0", "generator": "GraphSeam"},
        "scene": 0,
        "scenes": [{"nodes": [0]}],
        "nodes": [{"mesh": 0, "name": name}],
        "meshes": [{"name": name, "primitives": [{"attributes": attributes, "indices": 0, "mode": 4}]}],
        "accessors": accessors,
        "bufferViews": views,
        "buffers": [buffer],
    }
    text = json.dumps(doc, separators=(",", ":")).encode("utf-8")
    if not binary:
        return text
    text += b" " * (-len(text) % 4)
    total = 12 + 8 + len(text) + 8 + len(body)
    return (struct.pack("<4sII", _GLB_MAGIC, 2, total) + struct.pack("<II", len(text), _CHUNK_JSON) + text
            + struct.pack("<II", len(body), _CHUNK_BIN) + bytes(body))


def write_gltf(path: str | Path, mesh: Mesh, corner_uvs: np.ndarray | None = None, normals: bool = True) -> None:
    """Write ``mesh`` as glTF 2.0, atomically: ``.glb`` (binary) or ``.gltf`` (JSON, buffer embedded as base64).

    Args:
        path: target file; the suffix picks the container.
        mesh: the triangle mesh.
        corner_uvs: ``(F, 3, 2)`` UVs to write as ``TEXCOORD_0`` (default: the mesh's own; none written when both
            are None). Vertices are split where their corners' UVs differ, so reading the file back with
            :func:`read_gltf` gives the same mesh topology and the same seams.
        normals: also write area-weighted vertex ``NORMAL`` s (shared across UV splits, so shading stays smooth).
    """
    path = Path(path)
    suffix = path.suffix.lower()
    if suffix not in (".glb", ".gltf"):
        raise MeshError(path, f"cannot write glTF to a {suffix or 'suffix-less'} file (use .glb or .gltf)")
    corner_uvs = mesh.corner_uvs if corner_uvs is None else corner_uvs
    atomic_write_bytes(path, gltf_bytes(mesh, corner_uvs, binary=suffix == ".glb", normals=normals,
                                        name=Path(mesh.name).stem or "mesh"))

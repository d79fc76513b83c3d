"""Writing glTF 2.0 (``.glb`` binary or ``.gltf`` JSON with an embedded base64 buffer): one node, one triangle
primitive, vertices split where their corners' UVs differ so that reading the file back gives the same topology
and seams. ``TEXCOORD_0`` stores ``(u, 1 - v)`` (glTF's v points down); ``NORMAL`` s are the area-weighted vertex
normals of :func:`core.geometry.vertex_normals`, shared across UV splits so shading stays smooth. The primitive
has a default material (:data:`DEFAULT_MATERIAL`: light grey, rough, double-sided), since viewers such as three.js
and trimesh show UVs only on a material.
"""

from __future__ import annotations

import base64
import json
import struct
from pathlib import Path

import numpy as np

from core import geometry
from core.errors import MeshError
from core.io.atomic import atomic_write_bytes
from core.io.gltf_document import CHUNK_BIN, CHUNK_JSON, GLB_MAGIC
from core.mesh import Mesh

DEFAULT_MATERIAL = {"name": "GraphSeam", "doubleSided": True,
                    "pbrMetallicRoughness": {"baseColorFactor": [0.8, 0.8, 0.8, 1.0], "metallicFactor": 0.0,
                                             "roughnessFactor": 1.0}}
"""The material of every written primitive: a texture can be assigned to it in any viewer or DCC tool."""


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
        nrm = geometry.vertex_normals(mesh.vertices, mesh.faces, fallback=(0.0, 0.0, 1.0))[source]
        nrm = nrm.astype(np.float32)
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
        "meshes": [{"name": name, "primitives": [{"attributes": attributes, "indices": 0, "material": 0,
                                                     "mode": 4}]}],
        "materials": [DEFAULT_MATERIAL],
        "accessors": accessors,
        "bufferViews": views,
        "buffers": [buffer],
    }
    text = json.dumps(doc, separators=(",", ":")).encode("utf-8")
    if not binary:
        return text
    text += b" " * (-len(text) % 4)
    total = 12 + 8 + len(text) + 8 + len(body)
    return (struct.pack("<4sII", GLB_MAGIC, 2, total) + struct.pack("<II", len(text), CHUNK_JSON) + text
            + struct.pack("<II", len(body), CHUNK_BIN) + bytes(body))


def write_gltf(path: str | Path, mesh: Mesh, corner_uvs: np.ndarray | None = None, normals: bool = True) -> None:
    """Write ``mesh`` as glTF 2.0, atomically: ``.glb`` (binary) or ``.gltf`` (JSON, buffer embedded as base64).

    Args:
        path: target file; the suffix picks the container.
        mesh: the triangle mesh.
        corner_uvs: ``(F, 3, 2)`` UVs to write as ``TEXCOORD_0`` (default: the mesh's own; none written when both
            are None). Vertices are split where their corners' UVs differ, so reading the file back with
            :func:`core.io.gltf.read_gltf` gives the same mesh topology and the same seams.
        normals: also write area-weighted vertex ``NORMAL`` s (shared across UV splits, so shading stays smooth).
    """
    path = Path(path)
    suffix = path.suffix.lower()
    if suffix not in (".glb", ".gltf"):
        raise MeshError(path, f"cannot write glTF to a {suffix or 'suffix-less'} file (use .glb or .gltf)")
    corner_uvs = mesh.corner_uvs if corner_uvs is None else corner_uvs
    atomic_write_bytes(path, gltf_bytes(mesh, corner_uvs, binary=suffix == ".glb", normals=normals,
                                        name=Path(mesh.name).stem or "mesh"))

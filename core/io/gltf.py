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

# The format's one import path: reading, writing and the weld they rely on live in their own modules.
from core.io.gltf_read import read_gltf
from core.io.gltf_write import gltf_bytes, split_corners, write_gltf
from core.io.polygons import WELD_RELATIVE

__all__ = ["WELD_RELATIVE", "gltf_bytes", "read_gltf", "split_corners", "write_gltf"]

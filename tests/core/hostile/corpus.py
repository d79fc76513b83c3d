"""Generators of the hostile corpus: small valid assets and the crafted variants of each finding.

Every generator writes into a folder it is given and returns the path (or the JSON document, for the tests to
damage further), so each test builds exactly the files it needs in its own temporary folder.
"""

from __future__ import annotations

import base64
import json
import os
import struct
from pathlib import Path

import numpy as np

from core.io.gltf import gltf_bytes
from core.io.obj import write_obj
from core.mesh import Mesh


def seam_grid(n: int = 4) -> Mesh:
    """An n x n grid of quads (2 triangles each) whose UVs are cut along the column x = n/2."""
    xs, ys = np.meshgrid(np.arange(n + 1), np.arange(n + 1), indexing="xy")
    vertices = np.column_stack([xs.ravel(), ys.ravel(), np.zeros(xs.size)]).astype(float)
    faces = []
    for j in range(n):
        for i in range(n):
            a, b, c, d = j * (n + 1) + i, j * (n + 1) + i + 1, (j + 1) * (n + 1) + i + 1, (j + 1) * (n + 1) + i
            faces += [[a, b, c], [a, c, d]]
    faces = np.array(faces)
    corner_uvs = vertices[faces][:, :, :2] / n
    corner_uvs[vertices[faces][:, :, 0].mean(axis=1) > n / 2] += [2.0, 0.0]
    return Mesh(vertices, faces, corner_uvs=corner_uvs, name="grid")


def labelled_obj(folder: Path, name: str = "grid.obj", n: int = 4) -> Path:
    path = Path(folder) / name
    write_obj(path, seam_grid(n))
    return path


def gltf_parts(n: int = 3) -> tuple[dict, bytes]:
    """A glTF 2.0 document of :func:`seam_grid` and its buffer's bytes (the document's buffer 0 has no uri)."""
    doc = json.loads(gltf_bytes(seam_grid(n), seam_grid(n).corner_uvs, binary=False))
    data = base64.b64decode(doc["buffers"][0].pop("uri").split(",", 1)[1])
    return doc, data


def external_gltf(folder: Path, uri: str = "grid.bin", name: str = "t.gltf", doc: dict | None = None) -> Path:
    """A ``.gltf`` whose buffer 0 is the file ``uri``; ``grid.bin`` (the real bytes) is written beside it."""
    folder = Path(folder)
    base, data = gltf_parts()
    doc = json.loads(json.dumps(doc or base))
    (folder / "grid.bin").write_bytes(data)
    doc["buffers"][0]["uri"] = uri
    path = folder / name
    path.write_text(json.dumps(doc))
    return path


def glb(folder: Path, doc: dict, binary: bytes = b"", name: str = "t.glb") -> Path:
    """A GLB v2 container of ``doc`` and a binary chunk."""
    text = json.dumps(doc).encode()
    text += b" " * (-len(text) % 4)
    binary += b"\x00" * (-len(binary) % 4)
    chunks = struct.pack("<II", len(text), 0x4E4F534A) + text
    if binary:
        chunks += struct.pack("<II", len(binary), 0x004E4942) + binary
    path = Path(folder) / name
    path.write_bytes(struct.pack("<4sII", b"glTF", 2, 12 + len(chunks)) + chunks)
    return path


def glb_with_uri(folder: Path, uri: str) -> Path:
    """A GLB whose buffer 0 names an external ``uri`` instead of its binary chunk."""
    doc, data = gltf_parts()
    doc["buffers"][0]["uri"] = uri
    return glb(folder, doc, data)


def instancing_doc(count: int, named: bool = False) -> dict:
    """``count`` nodes under one root, each placing mesh 0 (unnamed, or each with its own name)."""
    doc, data = gltf_parts(2)
    doc["buffers"][0]["uri"] = "data:application/octet-stream;base64," + base64.b64encode(data).decode()
    doc["nodes"] = [{"children": list(range(1, count + 1))}] + [
        {"mesh": 0, "translation": [float(i), 0.0, 0.0], **({"name": f"n{i}"} if named else {})}
        for i in range(count)]
    del doc["meshes"][0]["name"]
    doc["scenes"] = [{"nodes": [0]}]
    return doc


def dag_doc(levels: int) -> dict:
    """A chain of ``levels`` nodes, each listing the next one twice: 2**levels paths to the mesh."""
    doc = instancing_doc(1)
    doc["nodes"] = [{"children": [i + 1, i + 1]} for i in range(levels)] + [{"mesh": 0}]
    return doc


def write_json(path: Path, value) -> Path:
    Path(path).write_text(json.dumps(value))
    return Path(path)


def deep_json(depth: int, inner: str = "1") -> str:
    return "[" * depth + inner + "]" * depth


def tiny_model(folder: Path) -> Path:
    """A small GCN model folder (untrained weights), saved the usual way."""
    from core.learn.checkpoint import save_model
    from core.learn.config import FeatureConfig, ModelConfig
    from core.learn.models import build_model

    model = build_model(FeatureConfig(vertex=("position",)), ModelConfig(arch="gcn", hidden=4, layers=1))
    return save_model(Path(folder), model)


def damaged_model(source: Path, folder: Path, change) -> Path:
    """A copy of the model folder ``source`` whose ``model.json`` document went through ``change(doc)`` (which
    edits it in place, or returns replacement text)."""
    folder = Path(folder)
    folder.mkdir(parents=True, exist_ok=True)
    (folder / "weights.pt").write_bytes((Path(source) / "weights.pt").read_bytes())
    doc = json.loads((Path(source) / "model.json").read_text())
    text = change(doc)
    (folder / "model.json").write_text(text if isinstance(text, str) else json.dumps(doc))
    return folder


def stacked_triangles(folder: Path, copies: int = 2000) -> Path:
    """``copies`` identical triangles, each with its own three vertices (every position shared ``copies`` times)."""
    lines = []
    for k in range(copies):
        lines += ["v 0 0 0", "v 1 0 0", "v 0 1 0", f"f {3 * k + 1} {3 * k + 2} {3 * k + 3}"]
    path = Path(folder) / "stacked.obj"
    path.write_text("\n".join(lines) + "\n")
    return path


def sidecar_doc(entries) -> dict:
    return {"format": "graphseam-seam-labels", "schema_version": 1, "seams": [list(map(float, e)) for e in entries]}


def make_fifo(path: Path) -> Path:
    os.mkfifo(path)
    return Path(path)

"""The glTF container and its binary data: ``.gltf`` JSON or ``.glb`` chunks, buffers, buffer views, accessors.

:func:`parse_container` splits a file's bytes into the JSON document and the GLB binary chunk (GLB v2, or v1 binary
glTF); :class:`GltfDocument` resolves references by index (glTF 2.0 lists) or by id (glTF 1.0 dicts), loads
buffers lazily (the binary chunk, ``data:`` URIs or files beside the document) and reads accessors, sparse ones
included, as numpy arrays. Every malformed reference or short buffer is one :class:`~core.errors.MeshError`
naming the file. Reading meshes out of the document is :mod:`core.io.gltf_read`.
"""

from __future__ import annotations

import base64
import json
import struct
from pathlib import Path
from urllib.parse import unquote

import numpy as np

from core.errors import MeshError

_COMPONENT = {5120: np.int8, 5121: np.uint8, 5122: np.int16, 5123: np.uint16, 5125: np.uint32, 5126: np.float32}
_WIDTH = {"SCALAR": 1, "VEC2": 2, "VEC3": 3, "VEC4": 4, "MAT2": 4, "MAT3": 9, "MAT4": 16}
GLB_MAGIC = b"glTF"
CHUNK_JSON = 0x4E4F534A
CHUNK_BIN = 0x004E4942
_SINGULAR = {"accessors": "accessor", "bufferViews": "bufferView", "buffers": "buffer", "meshes": "mesh",
             "nodes": "node", "scenes": "scene"}


class GltfDocument:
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


def parse_container(path: Path, raw: bytes) -> tuple[dict, bytes | None]:
    """JSON document and binary chunk of a ``.gltf`` or ``.glb`` file's bytes."""
    glb_bin = None
    if raw[:4] == GLB_MAGIC:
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
                if chunk_type == CHUNK_JSON and json_bytes is None:
                    json_bytes = body
                elif chunk_type == CHUNK_BIN and glb_bin is None:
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

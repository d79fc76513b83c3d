"""The glTF container and its binary data: ``.gltf`` JSON or ``.glb`` chunks, buffers, buffer views, accessors.

:func:`parse_container` splits a file's bytes into the JSON document and the GLB binary chunk (GLB v2, or v1 binary
glTF); :class:`GltfDocument` resolves references by index (glTF 2.0 lists) or by id (glTF 1.0 dicts), loads
buffers lazily (the binary chunk, ``data:`` URIs or files inside the document's folder: :mod:`core.io.gltf_uri`) and reads accessors, sparse ones
included, as numpy arrays. Every malformed reference or short buffer is one :class:`~core.errors.MeshError`
naming the file. Reading meshes out of the document is :mod:`core.io.gltf_read`.
"""

from __future__ import annotations

import struct
from pathlib import Path

import numpy as np

from core.errors import MeshError
from core.io.gltf_uri import UriRefused, decode_data_uri, is_data_uri, read_asset_file, resolve_asset_uri
from core.jsonsafe import JsonProblem, parse as parse_json
from core.limits import brief, max_buffer_bytes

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
        self._accessors: dict = {}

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
        raise self.error(f"{_SINGULAR.get(kind, kind)} {brief(ref)} is referenced but does not exist")

    def object(self, kind: str, ref) -> dict:
        """:meth:`item` that must be a JSON object (a clear error naming it otherwise)."""
        found = self.item(kind, ref)
        if not isinstance(found, dict):
            raise self.error(f"{_SINGULAR.get(kind, kind)} {brief(ref)} is not a JSON object")
        return found

    def refs(self, kind: str) -> list:
        coll = self.doc.get(kind) or []
        return list(range(len(coll))) if isinstance(coll, list) else list(coll)

    def buffer(self, ref):
        """The bytes of buffer ``ref`` (a ``bytes`` or ``memoryview``), cut to its declared ``byteLength``."""
        key = ref if _hashable(ref) else repr(ref)
        if key in self._buffers:
            return self._buffers[key]
        buf = self.object("buffers", ref)
        uri = buf.get("uri")
        length = buf.get("byteLength")
        if length is not None and (not isinstance(length, int) or isinstance(length, bool) or length < 0):
            raise self.error(f"buffer {brief(ref)} has an invalid byteLength {brief(length)}")
        if length is not None and length > max_buffer_bytes():
            raise self.error(f"buffer {brief(ref)} declares {brief(length)} bytes, more than the limit of "
                             f"{max_buffer_bytes()} (GRAPHSEAM_MAX_BUFFER_BYTES)")
        try:
            if uri is None or ref == "binary_glTF":
                if self.glb_bin is None:
                    raise self.error(f"buffer {brief(ref)} has no uri and the file has no binary chunk")
                data = memoryview(self.glb_bin)
            elif is_data_uri(uri):
                data = decode_data_uri(uri)
            else:
                data = self._external(uri, length)
        except UriRefused as exc:
            raise self.error(f"buffer {brief(ref)}: uri {brief(uri)} refused: {exc}") from None
        if length is not None:
            if len(data) < length:
                raise self.error(f"buffer {brief(ref)} is truncated (byteLength {length}, only {len(data)} bytes "
                                 "present)")
            data = data[:length]
        self._buffers[key] = data
        return data

    def _external(self, uri: str, length: int | None) -> bytes:
        target = resolve_asset_uri(self.path, uri)
        try:
            return read_asset_file(target, length)
        except OSError as exc:
            raise self.error(f"cannot read buffer file {brief(uri)} ({exc.strerror or type(exc).__name__})") from None

    def _read_view(self, view_ref, byte_offset, dtype, count: int, width: int, stride, what: str) -> np.ndarray:
        view = self.item("bufferViews", view_ref)
        if not isinstance(view, dict):
            raise self.error(f"{what}: bufferView {brief(view_ref)} is not a JSON object")
        data = self.buffer(view.get("buffer"))
        elem = np.dtype(dtype).itemsize * width
        view_offset = _index(self, view.get("byteOffset", 0), f"{what}: bufferView byteOffset")
        view_length = _index(self, view.get("byteLength", len(data)), f"{what}: bufferView byteLength")
        stride = view.get("byteStride") or stride or elem
        if not isinstance(stride, int) or isinstance(stride, bool) or not elem <= stride <= 1 << 16:
            raise self.error(f"{what}: byteStride {brief(stride)} is invalid (elements are {elem} bytes)")
        start = view_offset + _index(self, byte_offset, f"{what}: byteOffset")
        end = start + stride * (count - 1) + elem if count else start
        limit = min(view_offset + view_length, len(data))
        if end > limit:
            raise self.error(f"{what} reads past the end of its buffer (needs {brief(end)} bytes, the buffer view "
                             f"ends at {limit})")
        if count == 0:
            return np.zeros((0, width), dtype=dtype)
        arr = np.ndarray((count, width), dtype=np.dtype(dtype).newbyteorder("<"), buffer=data, offset=start,
                         strides=(stride, np.dtype(dtype).itemsize))
        return arr.astype(dtype)

    def accessor(self, ref, what: str) -> np.ndarray:
        """``(count, width)`` values of an accessor (normalized integers scaled to [0, 1] or [-1, 1]), read once
        however many primitives use it (read-only: copy before changing it)."""
        key = repr(ref)
        if key not in self._accessors:
            out = self._read_accessor(ref, what)
            out.flags.writeable = False
            self._accessors[key] = out
        return self._accessors[key]

    def _read_accessor(self, ref, what: str) -> np.ndarray:
        acc = self.item("accessors", ref)
        what = f"{what} (accessor {brief(ref)})"
        if not isinstance(acc, dict):
            raise self.error(f"{what} is not a JSON object")
        dtype = _COMPONENT.get(acc.get("componentType")) if _hashable(acc.get("componentType")) else None
        width = _WIDTH.get(acc.get("type")) if _hashable(acc.get("type")) else None
        count = acc.get("count")
        if dtype is None or width is None or not isinstance(count, int) or isinstance(count, bool) or count < 0:
            raise self.error(f"{what} has an unknown componentType/type/count "
                             f"({brief(acc.get('componentType'))}, {brief(acc.get('type'))}, {brief(count)})")
        if count * width * 8 > max_buffer_bytes():
            raise self.error(f"{what} declares {count} elements, more than the buffer limit allows "
                             f"({max_buffer_bytes()} bytes, GRAPHSEAM_MAX_BUFFER_BYTES)")
        if "bufferView" in acc:
            out = self._read_view(acc["bufferView"], acc.get("byteOffset", 0), dtype, count, width,
                                  acc.get("byteStride"), what)
        else:
            out = np.zeros((count, width), dtype=dtype)
        sparse = acc.get("sparse")
        if sparse:
            n = sparse["count"]
            if not isinstance(n, int) or isinstance(n, bool) or not 0 <= n <= count:
                raise self.error(f"{what} has a sparse count {brief(n)} outside 0..{count}")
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
        doc = parse_json(json_bytes)
    except JsonProblem as exc:
        raise MeshError(path, f"not a glTF file ({exc})") from None
    if not isinstance(doc, dict):
        raise MeshError(path, "not a glTF file (the JSON is not an object)")
    return doc, glb_bin


def _hashable(value) -> bool:
    return isinstance(value, (str, int, float, type(None)))


def _index(d: GltfDocument, value, what: str) -> int:
    """A byte offset or length from the file: a non-negative integer below 2**53."""
    if not isinstance(value, int) or isinstance(value, bool) or not 0 <= value < 1 << 53:
        raise d.error(f"{what} {brief(value)} is not a valid byte count")
    return value

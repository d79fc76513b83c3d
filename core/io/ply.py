"""Stanford PLY reading (ascii, binary little- and big-endian) and writing.

Reading keeps the geometry (``vertex`` x, y, z and ``face`` vertex_indices / vertex_index) plus UVs where the file has
them: per face corner (a ``texcoord`` list of 2n floats, MeshLab's convention), or per vertex (``u v``, ``s t`` or
``texture_u texture_v``). Per-vertex UVs imply the exporter split vertices at UV seams, so those files are welded
back by position like glTF. Polygons are triangulated as in OBJ (no new vertices, diagonals never seams); other
elements are skipped. Writing stores triangles and, when given, per-corner ``texcoord`` lists.
"""

from __future__ import annotations

from pathlib import Path

import numpy as np

from core.errors import MeshError, warn_repair
from core.mesh import Mesh
from core.io.atomic import atomic_write_bytes
from core.io.files import read_mesh_bytes
from core.io.polygons import triangulate_polygons, weld_positions
from core.limits import brief

_TYPES = {
    "char": "i1", "int8": "i1", "uchar": "u1", "uint8": "u1", "short": "i2", "int16": "i2", "ushort": "u2",
    "uint16": "u2", "int": "i4", "int32": "i4", "uint": "u4", "uint32": "u4", "float": "f4", "float32": "f4",
    "double": "f8", "float64": "f8",
}
_UV_NAMES = (("u", "v"), ("s", "t"), ("texture_u", "texture_v"), ("texture_s", "texture_t"))


class _Element:
    def __init__(self, name: str, count: int):
        self.name = name
        self.count = count
        self.props: list[tuple[str, str, str | None]] = []  # (name, value type, list count type or None)

    def prop(self, name: str):
        return next((p for p in self.props if p[0] == name), None)


def _parse_header(path: Path, raw: bytes) -> tuple[str, list[_Element], int]:
    if not raw.startswith(b"ply"):
        raise MeshError(path, "not a PLY file (it does not start with 'ply')")
    end = raw.find(b"end_header")
    if end < 0:
        raise MeshError(path, "PLY header has no end_header line (truncated or not a PLY file)")
    nl = raw.find(b"\n", end)
    body_start = len(raw) if nl < 0 else nl + 1
    try:
        header = raw[:end].decode("ascii")
    except UnicodeDecodeError:
        raise MeshError(path, "PLY header is not ASCII text") from None
    fmt = None
    elements: list[_Element] = []
    for lineno, line in enumerate(header.splitlines(), start=1):
        parts = line.split()
        if not parts or parts[0] in ("ply", "comment", "obj_info"):
            continue
        try:
            if parts[0] == "format":
                fmt = parts[1]
                if fmt not in ("ascii", "binary_little_endian", "binary_big_endian"):
                    raise MeshError(path, f"header line {lineno}: unknown PLY format {brief(fmt)}")
            elif parts[0] == "element":
                count = int(parts[2])
                if not 0 <= count < 1 << 40:
                    raise ValueError
                elements.append(_Element(parts[1], count))
            elif parts[0] == "property":
                if not elements:
                    raise MeshError(path, f"header line {lineno}: property before any element")
                if elements[-1].prop(parts[-1]) is not None:
                    raise MeshError(path, f"header line {lineno}: property {brief(parts[-1])} given twice")
                if parts[1] == "list":
                    if parts[2] not in _TYPES or parts[3] not in _TYPES:
                        raise MeshError(path, f"header line {lineno}: unknown PLY type in {brief(line.strip())}")
                    elements[-1].props.append((parts[4], _TYPES[parts[3]], _TYPES[parts[2]]))
                else:
                    if parts[1] not in _TYPES:
                        raise MeshError(path, f"header line {lineno}: unknown PLY type {brief(parts[1])}")
                    elements[-1].props.append((parts[2], _TYPES[parts[1]], None))
            else:
                raise MeshError(path, f"header line {lineno}: unexpected {line.strip()[:40]!r}")
        except MeshError:
            raise
        except (IndexError, ValueError):
            raise MeshError(path, f"header line {lineno}: malformed {line.strip()[:40]!r}") from None
    if fmt is None:
        raise MeshError(path, "PLY header has no format line")
    return fmt, elements, body_start


def _read_ascii(path: Path, text: str, elements: list[_Element]) -> dict:
    tokens = text.split()
    pos = 0
    out = {}
    for el in elements:
        has_list = any(p[2] for p in el.props)
        if not has_list:
            n = len(el.props) * el.count
            if pos + n > len(tokens):
                raise MeshError(path, f"truncated PLY data: element {brief(el.name)} needs {el.count} rows")
            try:
                table = np.asarray(tokens[pos:pos + n], dtype=np.float64).reshape(el.count, len(el.props))
            except ValueError:
                raise MeshError(path, f"malformed number in element {brief(el.name)}") from None
            pos += n
            out[el.name] = {p[0]: table[:, k] for k, p in enumerate(el.props)}
            continue
        cols: dict[str, list] = {p[0]: [] for p in el.props}
        try:
            for _ in range(el.count):
                for name, _, list_type in el.props:
                    if list_type:
                        k = int(tokens[pos])
                        if k < 0:
                            raise ValueError
                        cols[name].append([float(t) for t in tokens[pos + 1:pos + 1 + k]])
                        if len(cols[name][-1]) < k:
                            raise IndexError
                        pos += 1 + k
                    else:
                        cols[name].append(float(tokens[pos]))
                        pos += 1
        except IndexError:
            raise MeshError(path, f"truncated PLY data in element {brief(el.name)}") from None
        except ValueError:
            raise MeshError(path, f"malformed number in element {brief(el.name)} near token {pos}") from None
        out[el.name] = cols
    return out


def _read_binary(path: Path, data: bytes, elements: list[_Element], endian: str) -> dict:
    pos = 0
    out = {}
    for el in elements:
        scalar = [(p[0], endian + p[1]) for p in el.props]
        if not any(p[2] for p in el.props):
            dtype = np.dtype(scalar)
            need = dtype.itemsize * el.count
            if pos + need > len(data):
                raise MeshError(path, f"truncated PLY data: element {brief(el.name)} needs {need} bytes, "
                                      f"{max(len(data) - pos, 0)} left")
            table = np.frombuffer(data, dtype=dtype, count=el.count, offset=pos)
            pos += need
            out[el.name] = {p[0]: table[p[0]].astype(np.float64) for p in el.props}
            continue
        out[el.name], pos = _read_binary_lists(path, data, pos, el, endian)
    return out


def _read_binary_lists(path: Path, data: bytes, pos: int, el: _Element, endian: str):
    """Rows of an element with list properties. Fast path: every list has the first row's length."""
    first_lengths = []
    probe = pos
    try:
        for name, vt, lt in el.props:
            if lt:
                k = int(np.frombuffer(data, endian + lt, 1, probe)[0])
                first_lengths.append(k)
                probe += np.dtype(lt).itemsize + k * np.dtype(vt).itemsize
            else:
                probe += np.dtype(vt).itemsize
    except ValueError:
        if el.count:
            raise MeshError(path, f"truncated PLY data in element {brief(el.name)}") from None
    if el.count:
        fields, li = [], 0
        for name, vt, lt in el.props:
            if lt:
                fields += [(name + "#n", endian + lt), (name, endian + vt, (first_lengths[li],))]
                li += 1
            else:
                fields.append((name, endian + vt))
        dtype = np.dtype(fields)
        if pos + dtype.itemsize * el.count <= len(data):
            table = np.frombuffer(data, dtype=dtype, count=el.count, offset=pos)
            li, same = 0, True
            for name, _, lt in el.props:
                if lt:
                    same &= bool(np.all(table[name + "#n"] == first_lengths[li]))
                    li += 1
            if same:
                cols = {p[0]: table[p[0]].astype(np.float64) for p in el.props}
                return cols, pos + dtype.itemsize * el.count
    cols: dict[str, list] = {p[0]: [] for p in el.props}
    try:
        for _ in range(el.count):
            for name, vt, lt in el.props:
                if lt:
                    k = int(np.frombuffer(data, endian + lt, 1, pos)[0])
                    pos += np.dtype(lt).itemsize
                    cols[name].append(np.frombuffer(data, endian + vt, k, pos).astype(np.float64))
                    pos += k * np.dtype(vt).itemsize
                else:
                    cols[name].append(float(np.frombuffer(data, endian + vt, 1, pos)[0]))
                    pos += np.dtype(vt).itemsize
    except ValueError:
        raise MeshError(path, f"truncated PLY data in element {brief(el.name)}") from None
    return cols, pos


def read_ply(path: str | Path) -> Mesh:
    """Read a PLY file as a triangle :class:`Mesh` (geometry, plus UVs where present; see the module notes).

    Raises:
        MeshError: unreadable file, not PLY, malformed header or data, bad indices, no faces, non-finite values.
    """
    path = Path(path)
    raw = read_mesh_bytes(path)
    fmt, elements, body_start = _parse_header(path, raw)
    body = raw[body_start:]
    if fmt == "ascii":
        table = _read_ascii(path, body.decode("ascii", errors="replace"), elements)
    else:
        table = _read_binary(path, body, elements, "<" if fmt == "binary_little_endian" else ">")
    by_name = {el.name: el for el in elements}
    if "vertex" not in table or not all(by_name["vertex"].prop(c) for c in "xyz"):
        raise MeshError(path, "no vertex element with x, y, z properties")
    vx = table["vertex"]
    positions = np.column_stack([np.asarray(vx[c], dtype=np.float64) for c in "xyz"]).reshape(-1, 3)
    face_el = by_name.get("face")
    index_prop = None if face_el is None else (face_el.prop("vertex_indices") or face_el.prop("vertex_index"))
    if face_el is None or face_el.count == 0 or index_prop is None:
        raise MeshError(path, "no faces (a PLY point cloud or a file without a face element)")
    raw_polys = table["face"][index_prop[0]]
    n_v = len(positions)
    if isinstance(raw_polys, np.ndarray) and raw_polys.ndim == 2 and raw_polys.shape[1] == 3:
        return _triangles_mesh(path, positions, raw_polys.astype(np.int64), table, face_el, by_name)
    polys = [np.asarray(p).astype(np.int64).tolist() for p in raw_polys]
    for f, p in enumerate(polys):
        if len(p) < 3:
            raise MeshError(path, f"face {f} has {len(p)} vertices (a face needs at least 3)")
        if min(p) < 0 or max(p) >= n_v:
            bad = min(p) if min(p) < 0 else max(p)
            raise MeshError(path, f"face {f}: vertex index {bad} out of range (the file has {n_v} vertices)")

    texcoords = np.zeros((0, 2))
    polys_t = [None] * len(polys)
    if face_el.prop("texcoord"):
        lists = table["face"]["texcoord"]
        flat, polys_t, start = [], [], 0
        for f, (p, t) in enumerate(zip(polys, lists)):
            t = np.asarray(t, dtype=np.float64)
            if len(t) != 2 * len(p):
                raise MeshError(path, f"face {f}: texcoord has {len(t)} values for {len(p)} corners")
            flat.append(t.reshape(-1, 2))
            polys_t.append(list(range(start, start + len(p))))
            start += len(p)
        texcoords = np.concatenate(flat) if flat else texcoords
    else:
        uv_names = next((names for names in _UV_NAMES if all(by_name["vertex"].prop(n) for n in names)), None)
        if uv_names is not None:
            texcoords = np.column_stack([np.asarray(vx[n], dtype=np.float64) for n in uv_names])
            polys_t = [list(p) for p in polys]
            # Per-vertex UVs: the exporter split vertices at seams; weld them back so the surface is connected.
            positions, index = weld_positions(_weldable(path, positions))
            polys = [index[p].tolist() for p in polys]
    return triangulate_polygons(path, positions, texcoords, polys, polys_t, [0] * len(polys), ["default"])


def _weldable(path: Path, positions: np.ndarray) -> np.ndarray:
    """``positions`` when welding them is defined: finite, and spanning a finite box (double-precision files can
    hold coordinates near 1e308, whose extent overflows)."""
    if not np.isfinite(positions).all():
        raise MeshError(path, f"{int((~np.isfinite(positions).all(axis=1)).sum())} vertex position(s) "
                              "are NaN or infinite")
    with np.errstate(over="ignore", invalid="ignore"):
        extent = float(np.linalg.norm(np.ptp(positions, axis=0))) if len(positions) else 0.0
    if not np.isfinite(extent) or extent > 1e150:
        raise MeshError(path, "vertex positions are too large (their bounding box is beyond 1e150)")
    return positions


def _triangles_mesh(path: Path, positions: np.ndarray, faces: np.ndarray, table: dict, face_el: _Element,
                    by_name: dict) -> Mesh:
    """The all-triangles case, vectorized: same checks and repairs as the polygon path."""
    n_v = len(positions)
    bad = np.flatnonzero((faces < 0).any(axis=1) | (faces >= n_v).any(axis=1))
    if len(bad):
        row = faces[bad[0]]
        value = int(row.min()) if row.min() < 0 else int(row.max())
        raise MeshError(path, f"face {int(bad[0])}: vertex index {value} out of range (the file has {n_v} vertices)")
    corner_uvs = None
    if face_el.prop("texcoord"):
        tex = table["face"]["texcoord"]
        if not (isinstance(tex, np.ndarray) and tex.ndim == 2 and tex.shape[1] == 6):
            raise MeshError(path, "texcoord lists must hold 6 values per triangle")
        corner_uvs = tex.reshape(-1, 3, 2)
    else:
        vx = table["vertex"]
        uv_names = next((names for names in _UV_NAMES if all(by_name["vertex"].prop(n) for n in names)), None)
        if uv_names is not None:
            uv = np.column_stack([np.asarray(vx[n], dtype=np.float64) for n in uv_names])
            corner_uvs = uv[faces]
            positions, index = weld_positions(_weldable(path, positions))
            faces = index[faces]
    ok = (faces[:, 0] != faces[:, 1]) & (faces[:, 1] != faces[:, 2]) & (faces[:, 0] != faces[:, 2])
    if not ok.any():
        raise MeshError(path, "every face is degenerate (repeated vertices); nothing left")
    if not ok.all():
        warn_repair(path, f"dropped {int((~ok).sum())} degenerate face(s) with repeated vertices")
    n_polygons = len(faces)
    faces = faces[ok]
    corner_uvs = None if corner_uvs is None else corner_uvs[ok]
    if corner_uvs is not None and not np.isfinite(corner_uvs).all():
        raise MeshError(path, "texture coordinates contain NaN or infinite values")
    used, faces = np.unique(faces, return_inverse=True)
    vertices = positions[used]
    if not np.isfinite(vertices).all():
        bad_v = ~np.isfinite(vertices).all(axis=1)
        raise MeshError(path, f"{int(bad_v.sum())} vertex position(s) are NaN or infinite (the first is vertex "
                              f"{int(used[np.flatnonzero(bad_v)[0]])})")
    return Mesh(vertices=vertices, faces=faces.reshape(-1, 3), corner_uvs=corner_uvs, name=str(path),
                metadata={"source_vertex_ids": used, "n_polygons": n_polygons})


def ply_bytes(mesh: Mesh, corner_uvs: np.ndarray | None = None, binary: bool = True) -> bytes:
    """PLY file contents for ``mesh``: float32 positions, triangles, and per-corner ``texcoord`` when given."""
    has_uv = corner_uvs is not None
    header = ["ply", f"format {'binary_little_endian' if binary else 'ascii'} 1.0", "comment written by GraphSeam",
              f"element vertex {mesh.n_vertices}", "property float x", "property float y", "property float z",
              f"element face {mesh.n_faces}", "property list uchar int vertex_indices"]
    if has_uv:
        corner_uvs = np.asarray(corner_uvs, dtype=np.float64)
        if corner_uvs.shape != (mesh.n_faces, 3, 2):
            raise ValueError(f"corner_uvs must have shape ({mesh.n_faces}, 3, 2), got {corner_uvs.shape}")
        header.append("property list uchar float texcoord")
    head = ("\n".join(header + ["end_header"]) + "\n").encode("ascii")
    if not binary:
        lines = ["%.9g %.9g %.9g" % tuple(p) for p in mesh.vertices]
        for f, tri in enumerate(mesh.faces.tolist()):
            line = "3 %d %d %d" % tuple(tri)
            if has_uv:
                line += " 6 " + " ".join("%.9g" % x for x in corner_uvs[f].ravel())
            lines.append(line)
        return head + ("\n".join(lines) + "\n").encode("ascii")
    fields = [("n", "u1"), ("v", "<i4", (3,))] + ([("m", "u1"), ("t", "<f4", (6,))] if has_uv else [])
    rows = np.zeros(mesh.n_faces, dtype=np.dtype(fields))
    rows["n"] = 3
    rows["v"] = mesh.faces
    if has_uv:
        rows["m"] = 6
        rows["t"] = corner_uvs.reshape(-1, 6)
    return head + mesh.vertices.astype("<f4").tobytes() + rows.tobytes()


def write_ply(path: str | Path, mesh: Mesh, corner_uvs: np.ndarray | None = None, binary: bool = True) -> None:
    """Write ``mesh`` to PLY atomically, with per-corner ``texcoord`` from ``corner_uvs`` (default: the mesh's own)."""
    corner_uvs = mesh.corner_uvs if corner_uvs is None else corner_uvs
    atomic_write_bytes(path, ply_bytes(mesh, corner_uvs, binary=binary))

"""Wavefront OBJ reading and writing: the one OBJ writer of GraphSeam.

Reading keeps what a labelled mesh needs: positions, face-corner UVs (``vt``), and face groups (``g``, or ``o``
when a file has no groups). Quads are split along their shorter diagonal and n-gons fanned, with no new vertices;
the added diagonals are remembered so they are never taken for seams (:mod:`core.io.polygons`). Unreferenced
vertices are dropped. Writing (:func:`mesh_obj_text`, :func:`write_obj`) welds face corners into one ``vt`` entry
exactly when they share a vertex and a UV value, so the seams read back the same, and can put the split quads back.
"""

from __future__ import annotations

from pathlib import Path

import numpy as np

from core.errors import MeshError
from core.mesh import Mesh
from core.io.atomic import atomic_write_text
from core.io.files import read_mesh_bytes
from core.io.polygons import polygons_from_triangles, triangulate_polygons


def _parse_index(token: str, count: int, path, lineno: int, what: str) -> int:
    try:
        i = int(token)
    except ValueError:
        raise MeshError(path, f"line {lineno}: bad {what} index {token!r}") from None
    if i > 0:
        i -= 1
    elif i < 0:
        i += count
    else:
        raise MeshError(path, f"line {lineno}: {what} index 0 is invalid (OBJ indices start at 1)")
    if not 0 <= i < count:
        raise MeshError(path, f"line {lineno}: {what} index {token} out of range (the file has {count} so far)")
    return i


def read_obj(path: str | Path, group: str | None = None) -> Mesh:
    """Read an OBJ file as a triangle :class:`Mesh`.

    Args:
        path: the ``.obj`` file.
        group: keep only faces of this group (``g`` name), e.g. MakeHuman's ``body``.

    Raises:
        MeshError: unreadable file, malformed lines, bad indices, no faces, non-finite coordinates, or an
            unknown group.
    """
    path = Path(path)
    raw = read_mesh_bytes(path, allow_empty=True)
    if b"\x00" in raw[:4096]:
        raise MeshError(path, "not a text OBJ file (binary data)")
    doc = _parse_obj(path, raw.decode("utf-8", errors="replace"))
    if not doc.polys_v:
        what = (f"no faces (the file has {len(doc.positions)} vertices but no f lines)" if doc.positions
                else "no vertices or faces (empty or not an OBJ file)")
        raise MeshError(path, what)
    polys_v, polys_t, poly_group, group_names = doc.polys_v, doc.polys_t, doc.poly_group, doc.group_names
    if group is not None:
        if group not in doc.group_index:
            raise MeshError(path, f"no group named {group!r}; groups are: {', '.join(group_names[:20])}")
        gid = doc.group_index[group]
        keep = [i for i, g in enumerate(poly_group) if g == gid]
        polys_v = [polys_v[i] for i in keep]
        polys_t = [polys_t[i] for i in keep]
        poly_group = [0] * len(keep)
        group_names = [group]
    return triangulate_polygons(path, np.asarray(doc.positions, dtype=np.float64).reshape(-1, 3),
                                np.asarray(doc.texcoords, dtype=np.float64).reshape(-1, 2),
                                polys_v, polys_t, poly_group, group_names)


class _ObjDocument:
    """What :func:`_parse_obj` collects: positions, texture coordinates, polygons (vertex and ``vt`` indices,
    0-based) and their groups, in file order."""

    def __init__(self):
        self.positions: list[tuple[float, float, float]] = []
        self.texcoords: list[tuple[float, float]] = []
        self.polys_v: list[list[int]] = []
        self.polys_t: list[list[int] | None] = []
        self.poly_group: list[int] = []
        self.group_names: list[str] = []
        self.group_index: dict[str, int] = {}
        self.current_group = -1

    def set_group(self, name: str) -> None:
        if name not in self.group_index:
            self.group_index[name] = len(self.group_names)
            self.group_names.append(name)
        self.current_group = self.group_index[name]


def _parse_obj(path: Path, text: str) -> _ObjDocument:
    """The ``v``, ``vt``, ``f``, ``g`` and ``o`` lines of an OBJ file's text (``o`` only names groups when the file
    has no ``g``); other short tags are skipped, anything that is not OBJ syntax is an error."""
    doc = _ObjDocument()
    saw_g = False
    for lineno, line in enumerate(text.splitlines(), start=1):
        if not line or line[0] == "#":
            continue
        parts = line.split()
        if not parts:
            continue
        tag = parts[0]
        if tag == "v":
            try:
                doc.positions.append((float(parts[1]), float(parts[2]), float(parts[3])))
            except (ValueError, IndexError):
                raise MeshError(path, f"line {lineno}: malformed vertex {line.strip()[:60]!r}") from None
        elif tag == "vt":
            try:
                u = float(parts[1])
                v = float(parts[2]) if len(parts) > 2 else 0.0
            except (ValueError, IndexError):
                raise MeshError(path, f"line {lineno}: malformed texture coordinate {line.strip()[:60]!r}") from None
            doc.texcoords.append((u, v))
        elif tag == "f":
            _parse_face(path, lineno, parts, doc)
        elif tag == "g":
            saw_g = True
            doc.set_group(" ".join(parts[1:]) or "default")
        elif tag == "o" and not saw_g:
            doc.set_group(" ".join(parts[1:]) or "default")
        elif len(tag) > 12 or not tag.isprintable():
            raise MeshError(path, f"line {lineno}: not OBJ syntax ({line.strip()[:40]!r})")
    return doc


def _parse_face(path: Path, lineno: int, parts: list[str], doc: _ObjDocument) -> None:
    """Add the polygon of one ``f`` line (``parts`` split on whitespace) to ``doc``."""
    if len(parts) < 4:
        raise MeshError(path, f"line {lineno}: a face needs at least 3 vertices")
    vs, ts = [], []
    for tok in parts[1:]:
        fields = tok.split("/")
        vs.append(_parse_index(fields[0], len(doc.positions), path, lineno, "vertex"))
        if len(fields) > 1 and fields[1]:
            ts.append(_parse_index(fields[1], len(doc.texcoords), path, lineno, "texture coordinate"))
    if doc.current_group < 0:
        doc.set_group("default")
    doc.polys_v.append(vs)
    doc.polys_t.append(ts if len(ts) == len(vs) else None)
    doc.poly_group.append(doc.current_group)


def _obj_head(vertices: np.ndarray, uvs: np.ndarray | None, group: str | None, header: str) -> list[str]:
    """The lines before the faces: ``header`` as comments, ``v`` lines, ``vt`` lines and the ``g`` line."""
    out = [f"# {line}" for line in header.splitlines()] if header else []
    out += ["v %.9g %.9g %.9g" % tuple(p) for p in vertices]
    if uvs is not None:
        out += ["vt %.9g %.9g" % tuple(t) for t in uvs]
    if group:
        out.append(f"g {group}")
    return out


def obj_text(vertices: np.ndarray, faces: np.ndarray, uvs: np.ndarray | None = None,
             face_uvs: np.ndarray | None = None, group: str | None = None, header: str = "") -> str:
    """OBJ text for ``vertices (V,3)``, ``faces (F,3)`` and optional ``uvs (T,2)`` with ``face_uvs (F,3)``."""
    out = _obj_head(vertices, uvs, group, header)
    f1 = faces + 1
    if uvs is not None and face_uvs is not None:
        t1 = face_uvs + 1
        out += [f"f {a}/{ta} {b}/{tb} {c}/{tc}" for (a, b, c), (ta, tb, tc) in zip(f1.tolist(), t1.tolist())]
    else:
        out += [f"f {a} {b} {c}" for a, b, c in f1.tolist()]
    return "\n".join(out) + "\n"


def mesh_obj_text(mesh: Mesh, corner_uvs: np.ndarray | None = None, group: str | None = None, header: str = "",
                  quads: bool = False) -> str:
    """OBJ text of ``mesh``: ``vt`` from ``corner_uvs (F,3,2)`` (default: the mesh's own; none when both are None,
    see :func:`corner_uvs_to_indexed`), a ``g group`` line when ``group`` is given, ``header`` as comments.

    ``quads=True`` writes the quads the reader split back as quads (only with UVs, and only when every polygon
    had at most four corners: :func:`core.io.polygons.polygons_from_triangles`), so a labelled quad mesh keeps
    its polygons; otherwise the faces are the mesh's triangles.
    """
    corner_uvs = mesh.corner_uvs if corner_uvs is None else corner_uvs
    if corner_uvs is None:
        return obj_text(mesh.vertices, mesh.faces, group=group, header=header)
    uvs, face_uvs = corner_uvs_to_indexed(corner_uvs, mesh.faces)
    polygons = polygons_from_triangles(mesh) if quads else None
    if polygons is None:
        return obj_text(mesh.vertices, mesh.faces, uvs, face_uvs, group=group, header=header)
    quad_v, quad_t = polygons
    # vt index of each quad corner: the same corner in whichever of the two triangles holds it.
    quad_uv = np.empty_like(quad_v)
    for c in range(4):
        for t in range(2):
            face = quad_t[:, t]
            hit = mesh.faces[face] == quad_v[:, c:c + 1]
            found = hit.any(axis=1)
            if t == 0:
                quad_uv[:, c] = np.where(found, face_uvs[face, np.argmax(hit, axis=1)], -1)
            else:
                quad_uv[:, c] = np.where(quad_uv[:, c] >= 0, quad_uv[:, c], face_uvs[face, np.argmax(hit, axis=1)])
    in_quad = np.zeros(mesh.n_faces, dtype=bool)
    in_quad[quad_t.reshape(-1)] = True
    # Each quad is written where its first triangle was, so the face order follows the mesh's.
    order_key = np.r_[quad_t.min(axis=1), np.nonzero(~in_quad)[0]]
    polys = [list(q) for q in quad_v] + [list(f) for f in mesh.faces[~in_quad]]
    tex = [list(q) for q in quad_uv] + [list(f) for f in face_uvs[~in_quad]]
    lines = _obj_head(mesh.vertices, uvs, group, header)
    for i in np.argsort(order_key, kind="stable"):
        lines.append("f " + " ".join(f"{v + 1}/{t + 1}" for v, t in zip(polys[i], tex[i])))
    return "\n".join(lines) + "\n"


def corner_uvs_to_indexed(corner_uvs: np.ndarray, faces: np.ndarray, tol: float = 0.0):
    """Weld face-corner UVs ``(F,3,2)`` into a ``vt`` table: corners share an entry when they have the same
    vertex and the same UV value. Returns ``(uvs (T,2), face_uvs (F,3))``."""
    flat = corner_uvs.reshape(-1, 2)
    key_uv = np.round(flat / tol).astype(np.int64) if tol > 0 else flat
    keys = np.column_stack([faces.reshape(-1).astype(np.float64), key_uv.astype(np.float64)])
    _, first, inverse = np.unique(keys, axis=0, return_index=True, return_inverse=True)
    return flat[first], inverse.reshape(-1, 3)


def write_obj(path: str | Path, mesh: Mesh, corner_uvs: np.ndarray | None = None, group: str | None = None,
              header: str = "written by GraphSeam", quads: bool = False) -> None:
    """Write ``mesh`` to OBJ atomically, with ``vt`` from ``corner_uvs`` (default: the mesh's own): the text of
    :func:`mesh_obj_text` (triangles, or with ``quads`` the quads the reader split)."""
    atomic_write_text(path, mesh_obj_text(mesh, corner_uvs, group=group, header=header, quads=quads))

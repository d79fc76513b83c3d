"""Wavefront OBJ reading and writing.

Reading keeps what a labelled mesh needs: positions, face-corner UVs (``vt``), and face groups (``g``, or ``o``
when a file has no groups). Quads are split along their shorter diagonal and n-gons fanned, with no new vertices;
the added diagonals are remembered so they are never taken for seams. Unreferenced vertices are dropped.
"""

from __future__ import annotations

import math
from pathlib import Path

import numpy as np

from core.errors import MeshError, warn_repair
from core.mesh import Mesh
from core.io.atomic import atomic_write_text
from core.io.files import read_mesh_bytes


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
    text = raw.decode("utf-8", errors="replace")

    positions: list[tuple[float, float, float]] = []
    texcoords: list[tuple[float, float]] = []
    polys_v: list[list[int]] = []
    polys_t: list[list[int] | None] = []
    poly_group: list[int] = []
    group_names: list[str] = []
    group_index: dict[str, int] = {}
    current_group = -1
    saw_g = False

    def set_group(name: str):
        nonlocal current_group
        if name not in group_index:
            group_index[name] = len(group_names)
            group_names.append(name)
        current_group = group_index[name]

    for lineno, line in enumerate(text.splitlines(), start=1):
        if not line or line[0] == "#":
            continue
        parts = line.split()
        if not parts:
            continue
        tag = parts[0]
        if tag == "v":
            try:
                positions.append((float(parts[1]), float(parts[2]), float(parts[3])))
            except (ValueError, IndexError):
                raise MeshError(path, f"line {lineno}: malformed vertex {line.strip()[:60]!r}") from None
        elif tag == "vt":
            try:
                u = float(parts[1])
                v = float(parts[2]) if len(parts) > 2 else 0.0
            except (ValueError, IndexError):
                raise MeshError(path, f"line {lineno}: malformed texture coordinate {line.strip()[:60]!r}") from None
            texcoords.append((u, v))
        elif tag == "f":
            if len(parts) < 4:
                raise MeshError(path, f"line {lineno}: a face needs at least 3 vertices")
            vs, ts = [], []
            for tok in parts[1:]:
                fields = tok.split("/")
                vs.append(_parse_index(fields[0], len(positions), path, lineno, "vertex"))
                if len(fields) > 1 and fields[1]:
                    ts.append(_parse_index(fields[1], len(texcoords), path, lineno, "texture coordinate"))
            if current_group < 0:
                set_group("default")
            polys_v.append(vs)
            polys_t.append(ts if len(ts) == len(vs) else None)
            poly_group.append(current_group)
        elif tag == "g":
            saw_g = True
            set_group(" ".join(parts[1:]) or "default")
        elif tag == "o" and not saw_g:
            set_group(" ".join(parts[1:]) or "default")
        elif len(tag) > 12 or not tag.isprintable():
            raise MeshError(path, f"line {lineno}: not OBJ syntax ({line.strip()[:40]!r})")

    if not polys_v:
        what = (f"no faces (the file has {len(positions)} vertices but no f lines)" if positions
                else "no vertices or faces (empty or not an OBJ file)")
        raise MeshError(path, what)

    if group is not None:
        if group not in group_index:
            raise MeshError(path, f"no group named {group!r}; groups are: {', '.join(group_names[:20])}")
        gid = group_index[group]
        keep = [i for i, g in enumerate(poly_group) if g == gid]
        polys_v = [polys_v[i] for i in keep]
        polys_t = [polys_t[i] for i in keep]
        poly_group = [0] * len(keep)
        group_names = [group]

    return _triangulate(path, np.asarray(positions, dtype=np.float64).reshape(-1, 3),
                        np.asarray(texcoords, dtype=np.float64).reshape(-1, 2),
                        polys_v, polys_t, poly_group, group_names)


def _triangulate(path, positions, texcoords, polys_v, polys_t, poly_group, group_names) -> Mesh:
    tris, tri_t, tri_g, diag = [], [], [], []
    dropped = 0
    any_uv = any(t is not None for t in polys_t)
    missing_uv = 0
    for vs, ts, g in zip(polys_v, polys_t, poly_group):
        # Drop consecutive repeats (a common export artefact) before deciding what the polygon is.
        idx = [k for k in range(len(vs)) if vs[k] != vs[k - 1]]
        if len(set(vs[k] for k in idx)) < 3:
            dropped += 1
            continue
        vs = [vs[k] for k in idx]
        ts = None if ts is None else [ts[k] for k in idx]
        n = len(vs)
        if n == 3:
            corners = [(0, 1, 2)]
        elif n == 4:
            p = positions[vs]
            if np.linalg.norm(p[0] - p[2]) <= np.linalg.norm(p[1] - p[3]):
                corners = [(0, 1, 2), (0, 2, 3)]
            else:
                corners = [(1, 2, 3), (1, 3, 0)]
        else:
            corners = [(0, k, k + 1) for k in range(1, n - 1)]
        for c in corners:
            tri = [vs[c[0]], vs[c[1]], vs[c[2]]]
            if len(set(tri)) < 3:
                dropped += 1
                continue
            tris.append(tri)
            tri_g.append(g)
            # Corner edge k runs c[k] -> c[k+1]; it is a polygon edge when the two are neighbours in the polygon.
            diag.append([((c[(k + 1) % 3] - c[k]) % n) not in (1, n - 1) for k in range(3)])
            if ts is None:
                tri_t.append(None)
                missing_uv += 1
            else:
                tri_t.append([ts[c[0]], ts[c[1]], ts[c[2]]])
    if not tris:
        raise MeshError(path, "every face is degenerate (repeated vertices); nothing left")
    if dropped:
        warn_repair(path, f"dropped {dropped} degenerate face(s) with repeated vertices")

    faces = np.asarray(tris, dtype=np.int64)
    corner_uvs = None
    if any_uv:
        corner_uvs = np.empty((len(tris), 3, 2), dtype=np.float64)
        for f, t in enumerate(tri_t):
            if t is None:
                # A face without UVs is its own island: give its corners values no other face has.
                corner_uvs[f] = -1e6 - f
            else:
                corner_uvs[f] = texcoords[t]
        if missing_uv:
            warn_repair(path, f"{missing_uv} face(s) have no texture coordinates; they are treated as cut off")
        if not np.isfinite(corner_uvs).all():
            raise MeshError(path, "texture coordinates contain NaN or infinite values")

    used, faces = np.unique(faces, return_inverse=True)
    faces = faces.reshape(-1, 3)
    vertices = positions[used]
    if not np.isfinite(vertices).all():
        bad = ~np.isfinite(vertices).all(axis=1)
        first = int(used[np.flatnonzero(bad)[0]]) + 1
        raise MeshError(path, f"{int(bad.sum())} vertex position(s) are NaN or infinite (the first is vertex "
                              f"{first})")
    return Mesh(vertices=vertices, faces=faces, corner_uvs=corner_uvs,
                face_group=np.asarray(tri_g, dtype=np.int32), group_names=tuple(group_names),
                diagonal_corners=np.asarray(diag, dtype=bool), name=str(path),
                metadata={"source_vertex_ids": used, "n_polygons": len(polys_v)})


def _fmt(x: float) -> str:
    return repr(float(x)) if math.isfinite(x) else "0"


def obj_text(vertices: np.ndarray, faces: np.ndarray, uvs: np.ndarray | None = None,
             face_uvs: np.ndarray | None = None, group: str | None = None, header: str = "") -> str:
    """OBJ text for ``vertices (V,3)``, ``faces (F,3)`` and optional ``uvs (T,2)`` with ``face_uvs (F,3)``."""
    out = []
    if header:
        out += [f"# {line}" for line in header.splitlines()]
    out += ["v %.9g %.9g %.9g" % tuple(p) for p in vertices]
    if uvs is not None:
        out += ["vt %.9g %.9g" % tuple(t) for t in uvs]
    if group:
        out.append(f"g {group}")
    f1 = faces + 1
    if uvs is not None and face_uvs is not None:
        t1 = face_uvs + 1
        out += [f"f {a}/{ta} {b}/{tb} {c}/{tc}" for (a, b, c), (ta, tb, tc) in zip(f1.tolist(), t1.tolist())]
    else:
        out += [f"f {a} {b} {c}" for a, b, c in f1.tolist()]
    return "\n".join(out) + "\n"


def corner_uvs_to_indexed(corner_uvs: np.ndarray, faces: np.ndarray, tol: float = 0.0):
    """Weld face-corner UVs ``(F,3,2)`` into a ``vt`` table: corners share an entry when they have the same
    vertex and the same UV value. Returns ``(uvs (T,2), face_uvs (F,3))``."""
    flat = corner_uvs.reshape(-1, 2)
    key_uv = np.round(flat / tol).astype(np.int64) if tol > 0 else flat
    keys = np.column_stack([faces.reshape(-1).astype(np.float64), key_uv.astype(np.float64)])
    _, first, inverse = np.unique(keys, axis=0, return_index=True, return_inverse=True)
    return flat[first], inverse.reshape(-1, 3)


def write_obj(path: str | Path, mesh: Mesh, corner_uvs: np.ndarray | None = None, group: str | None = None) -> None:
    """Write ``mesh`` (triangles) to OBJ atomically, with ``vt`` from ``corner_uvs`` (default: the mesh's own)."""
    corner_uvs = mesh.corner_uvs if corner_uvs is None else corner_uvs
    if corner_uvs is None:
        text = obj_text(mesh.vertices, mesh.faces, group=group, header="written by GraphSeam")
    else:
        uvs, face_uvs = corner_uvs_to_indexed(corner_uvs, mesh.faces)
        text = obj_text(mesh.vertices, mesh.faces, uvs, face_uvs, group=group, header="written by GraphSeam")
    atomic_write_text(path, text)

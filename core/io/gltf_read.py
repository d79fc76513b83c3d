"""Reading glTF 2.0 / 1.0 meshes (``.gltf`` with its buffers, ``.glb``): see :mod:`core.io.gltf` for the rules.

Every triangle primitive (modes 4, 5, 6) of every mesh instance is placed with its node's world transform, the
vertices glTF splits at UV and normal seams are welded back (:func:`core.io.polygons.weld_positions`), and each
instance becomes one face group; a mesh placed many times is read and welded once. The container and accessors
are :mod:`core.io.gltf_document`, the bounded scene graph :mod:`core.io.gltf_scene`, where a ``uri`` may point
:mod:`core.io.gltf_uri`.
"""

from __future__ import annotations

from pathlib import Path

import numpy as np

from core.errors import MeshError, warn_repair
from core.io.files import read_mesh_bytes
from core.io.gltf_document import GltfDocument, parse_container
from core.io.gltf_scene import check_instanced_faces, named_instances
from core.io.polygons import weld_positions
from core.limits import brief, brief_text
from core.mesh import Mesh

_UNSUPPORTED_EXTENSIONS = ("KHR_draco_mesh_compression", "EXT_meshopt_compression", "KHR_meshopt_compression")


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
    except (TypeError, ValueError, IndexError, AttributeError, OverflowError) as exc:
        raise MeshError(path, f"malformed glTF ({type(exc).__name__}: {brief_text(exc, 160)})") from None


def _read_document(d: GltfDocument, group: str | None) -> Mesh:
    required = d.doc.get("extensionsRequired") or []
    bad = [e for e in required if e in _UNSUPPORTED_EXTENSIONS]
    if bad:
        raise d.error(f"uses {bad[0]} (compressed geometry), which GraphSeam cannot read; export without "
                      "compression")
    if not d.doc.get("meshes"):
        raise d.error("no meshes in this glTF file")
    instances, names = named_instances(d, group)
    check_instanced_faces(d, instances)
    all_v, all_f, all_uv, all_g = [], [], [], []
    offset = 0
    any_uv = False
    degenerate = 0
    geometry: dict = {}  # one read and weld per mesh, however many times the scene places it
    for run in _runs(instances):  # consecutive instances of one mesh are placed in one vectorized step
        m = instances[run[0]][0]
        if repr(m) not in geometry:
            geometry[repr(m)] = _mesh_geometry(d, m, names[run[0]])
        if geometry[repr(m)] is None:
            continue
        verts, faces, corner, has_uv, dropped = _place(geometry[repr(m)], [instances[i][1] for i in run])
        any_uv |= has_uv
        degenerate += dropped * len(run)
        all_v.append(verts)
        all_f.append(faces + offset)
        all_uv.append(corner)
        all_g.append(np.repeat(np.asarray(run, dtype=np.int32), len(faces) // len(run)))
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


def _mesh_geometry(d: GltfDocument, m, name: str):
    """One mesh in its own coordinates, welded: ``(vertices (n,3), faces (F,3), corner UVs (F,3,2) with NaN for
    faces of primitives without TEXCOORD_0, whether any face has UVs, degenerate faces dropped)``, or None when
    the mesh has no triangle primitive."""
    prims = d.object("meshes", m).get("primitives") or []
    pos_parts, tri_parts, uv_parts = [], [], []
    bases: dict = {}  # POSITION accessor -> its first vertex: primitives sharing positions share vertices
    base = 0
    for k, prim in enumerate(prims):
        if not isinstance(prim, dict):
            raise d.error(f"mesh {brief(m)} primitive {k} is not a JSON object")
        got = _primitive_triangles(d, m, k, prim)
        if got is None:
            continue
        pos, tris, uv = got
        key = repr((prim.get("attributes") or {}).get("POSITION"))
        if key not in bases:
            bases[key] = base
            pos_parts.append(pos)
            base += len(pos)
        tri_parts.append(tris + bases[key])
        uv_parts.append(None if uv is None else uv[tris])
    if not tri_parts:
        return None
    pos = np.concatenate(pos_parts)
    tris = np.concatenate(tri_parts)
    if not np.isfinite(pos).all():
        raise d.error(f"mesh {brief(name)}: {int((~np.isfinite(pos).all(axis=1)).sum())} vertex position(s) "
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
    return welded[used], faces.reshape(-1, 3), corner, any_uv, int((~ok).sum())


def _runs(instances) -> list[list[int]]:
    """Indices of ``instances`` in runs of consecutive instances of the same mesh."""
    runs: list[list[int]] = []
    for i, (m, _, _) in enumerate(instances):
        if runs and repr(instances[runs[-1][0]][0]) == repr(m):
            runs[-1].append(i)
        else:
            runs.append([i])
    return runs


def _place(geometry, matrices: list[np.ndarray]):
    """A mesh's geometry (:func:`_mesh_geometry`) placed once by each of ``matrices``: ``(world-space vertices,
    faces, corner UVs, any UVs, degenerate triangles per instance)``, instance after instance, the faces and
    corner UVs re-wound where a transform mirrors."""
    local, faces, corner, any_uv, dropped = geometry
    mats = np.stack(matrices)
    k, n = len(mats), len(local)
    verts = np.einsum("kij,nj->kni", mats[:, :3, :3], local) + mats[:, None, :3, 3]
    mirrored = np.linalg.det(mats[:, :3, :3]) < 0  # a mirroring transform reverses the winding
    all_faces = np.repeat(faces[None], k, axis=0)
    all_corner = np.repeat(corner[None], k, axis=0)
    all_faces[mirrored] = all_faces[mirrored][:, :, [0, 2, 1]]
    all_corner[mirrored] = all_corner[mirrored][:, :, [0, 2, 1]]
    all_faces += (np.arange(k) * n)[:, None, None]
    return verts.reshape(-1, 3), all_faces.reshape(-1, 3), all_corner.reshape(-1, 3, 2), any_uv, dropped

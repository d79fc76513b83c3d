"""Seam label sidecars: seams edited without a UV map, saved beside the mesh and keyed by vertex positions.

A sidecar lists each seam edge as the positions of its two endpoints, so it survives anything that keeps the
geometry: re-indexing vertices, reordering or re-winding faces, re-triangulating polygons (seams are polygon
edges, which every triangulation keeps), or a converter that duplicates vertices at UV splits. The format is in
``docs/formats.md``; the default sidecar of ``body.obj`` is ``body.obj.seams.json``.

Loading matches endpoints to mesh vertices within a tolerance relative to the mesh's bounding-box diagonal.
Entries that match no edge of the mesh are reported (a :class:`SeamLabelWarning`, or an error on request); when
none matches, it is always an error.
"""

from __future__ import annotations

import math
import warnings
from pathlib import Path

import numpy as np
from scipy.spatial import cKDTree

from core.errors import MeshError
from core.io.atomic import atomic_write_json
from core.jsonsafe import JsonProblem, read_json
from core.limits import brief
from core.mesh import Mesh, check_edge_array

SCHEMA_VERSION = 1
FORMAT_NAME = "graphseam-seam-labels"
SIDECAR_SUFFIX = ".seams.json"
MATCH_RELATIVE = 1e-6
"""Default matching tolerance: endpoints within this fraction of the mesh's bounding-box diagonal."""
MAX_MATCH_WORK = 50_000_000
"""Most candidate vertices, and most edge checks, one sidecar may need (bounds time and memory)."""
_CHUNK = 1 << 20
_SIGNIFICANT_BELOW_SIZE = 10
"""Coordinates are rounded to 10^(floor(log10(diagonal)) - this) so files stay exact to about 1e-10 of the size."""


class SeamLabelError(MeshError):
    """A seam sidecar that cannot be used: ``"<sidecar>: <problem>"``."""


class SeamLabelWarning(UserWarning):
    """Some sidecar entries did not match an edge of the mesh."""


def sidecar_path(mesh_path: str | Path) -> Path:
    """The default sidecar of a mesh file: ``<mesh file>.seams.json``."""
    mesh_path = Path(mesh_path)
    return mesh_path.with_name(mesh_path.name + SIDECAR_SUFFIX)


def _bbox(vertices: np.ndarray) -> tuple[np.ndarray, np.ndarray, float]:
    if len(vertices) == 0:
        return np.zeros(3), np.zeros(3), 0.0
    lo, hi = vertices.min(axis=0), vertices.max(axis=0)
    return lo, hi, float(np.linalg.norm(hi - lo))


def _decimals(diagonal: float) -> int:
    if not diagonal > 0:
        return 12
    return int(_SIGNIFICANT_BELOW_SIZE - math.floor(math.log10(diagonal)))


def seam_label_document(mesh: Mesh, seams: np.ndarray) -> dict:
    """The JSON object :func:`save_seam_labels` writes (see ``docs/formats.md``)."""
    seams = check_edge_array(mesh, seams, "seams").astype(bool)
    lo, hi, diag = _bbox(mesh.vertices)
    decimals = _decimals(diag)
    ends = mesh.vertices[mesh.edges[seams]]  # (S, 2, 3)
    rounded = np.round(ends.reshape(-1, 6), decimals)
    return {
        "format": FORMAT_NAME,
        "schema_version": SCHEMA_VERSION,
        "mesh": Path(mesh.name).name,
        "vertex_count": mesh.n_vertices,
        "edge_count": mesh.n_edges,
        "bbox": {"min": lo.tolist(), "max": hi.tolist()},
        "decimals": decimals,
        "seam_count": int(seams.sum()),
        "seams": rounded.tolist(),
    }


def save_seam_labels(path: str | Path, mesh: Mesh, seams: np.ndarray) -> None:
    """Write the seams ``(E,)`` bool of ``mesh`` to the sidecar ``path`` (atomically)."""
    if not np.isfinite(mesh.vertices).all():
        raise SeamLabelError(path, f"cannot save seams of {mesh.name}: vertex positions are NaN or infinite")
    atomic_write_json(path, seam_label_document(mesh, seams))


def _read_document(path: Path) -> dict:
    try:
        doc = read_json(path)
    except FileNotFoundError:
        raise SeamLabelError(path, "seam label file not found") from None
    except OSError as exc:
        raise SeamLabelError(path, f"cannot read seam label file ({exc.strerror or exc})") from None
    except JsonProblem as exc:
        raise SeamLabelError(path, f"not a seam label file ({exc})") from None
    if not isinstance(doc, dict) or doc.get("format") != FORMAT_NAME:
        raise SeamLabelError(path, f"not a seam label file (expected \"format\": \"{FORMAT_NAME}\")")
    version = doc.get("schema_version")
    if not isinstance(version, int) or isinstance(version, bool) or version < 1:
        raise SeamLabelError(path, f"bad schema_version {brief(version)}")
    if version > SCHEMA_VERSION:
        raise SeamLabelError(path, f"written by a newer GraphSeam (schema_version {brief(version)}; this version "
                                   f"reads up to {SCHEMA_VERSION})")
    return doc


def _seam_positions(path: Path, doc: dict) -> np.ndarray:
    seams = doc.get("seams")
    if not isinstance(seams, list):
        raise SeamLabelError(path, "\"seams\" must be a list of [x0, y0, z0, x1, y1, z1] entries")
    try:
        ends = np.asarray(seams, dtype=np.float64).reshape(len(seams), 6) if seams else np.zeros((0, 6))
    except (ValueError, TypeError, OverflowError):
        raise SeamLabelError(path, "\"seams\" must be a list of [x0, y0, z0, x1, y1, z1] entries "
                                   "(six numbers each)") from None
    if not np.isfinite(ends).all():
        raise SeamLabelError(path, "seam endpoint positions contain NaN or infinite values")
    return ends.reshape(-1, 2, 3)


def _incidence(mesh: Mesh) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """``(offsets (V+1,), edge ids, other endpoints)``: the edges at each vertex, grouped by vertex."""
    edges = np.asarray(mesh.edges, dtype=np.int64)
    rows = np.concatenate([edges[:, 0], edges[:, 1]])
    order = np.argsort(rows, kind="stable")
    eid = np.concatenate([np.arange(len(edges))] * 2)[order]
    other = np.concatenate([edges[:, 1], edges[:, 0]])[order]
    offsets = np.concatenate([[0], np.cumsum(np.bincount(rows, minlength=mesh.n_vertices))])
    return offsets, eid, other


def _expand(starts: np.ndarray, lengths: np.ndarray) -> np.ndarray:
    """The concatenated ranges ``starts[i] .. starts[i] + lengths[i]``."""
    total = int(lengths.sum())
    shift = np.repeat(starts - (np.cumsum(lengths) - lengths), lengths)
    return np.arange(total, dtype=np.int64) + shift


def match_seam_positions(mesh: Mesh, ends: np.ndarray, tol: float) -> tuple[np.ndarray, np.ndarray]:
    """Mesh edges whose endpoints lie within ``tol`` of ``ends (S, 2, 3)``.

    Returns ``(seams (E,) bool, matched (S,) bool)``. Where several vertices share a position (a crack), every
    edge between candidate vertices is marked. Bounded memory: identical entries are matched once, and from the
    end with fewer candidate vertices only the edges at those vertices are checked, in chunks (never all pairs of
    candidates); a sidecar and mesh that would need more than :data:`MAX_MATCH_WORK` checks is a ``ValueError``.
    """
    seams = np.zeros(mesh.n_edges, dtype=bool)
    if len(ends) == 0 or mesh.n_vertices == 0:
        return seams, np.zeros(len(ends), dtype=bool)
    flat = np.asarray(ends, dtype=np.float64).reshape(-1, 6)
    uniq, inverse = np.unique(flat, axis=0, return_inverse=True)
    tree = cKDTree(mesh.vertices)
    n_a = tree.query_ball_point(uniq[:, :3], tol, return_length=True)
    n_b = tree.query_ball_point(uniq[:, 3:], tol, return_length=True)
    from_a = n_a <= n_b
    near = np.where(from_a[:, None], uniq[:, :3], uniq[:, 3:])
    far = np.where(from_a[:, None], uniq[:, 3:], uniq[:, :3])
    counts = np.minimum(n_a, n_b).astype(np.int64)
    if counts.sum() > MAX_MATCH_WORK:
        raise ValueError(f"its endpoints match {int(counts.sum())} mesh vertices (many vertices share a position)")
    offsets, eid, other = _incidence(mesh)
    hit = np.zeros(len(uniq), dtype=bool)
    csum = np.cumsum(counts)
    work, start = 0, 0
    while start < len(uniq):
        stop = max(int(np.searchsorted(csum, (csum[start - 1] if start else 0) + _CHUNK, side="right")), start + 1)
        chunk, start = np.arange(start, stop), stop
        lists = tree.query_ball_point(near[chunk], tol)
        verts = np.concatenate([np.asarray(c, dtype=np.int64) for c in lists] + [np.zeros(0, np.int64)])
        entry = np.repeat(chunk, [len(c) for c in lists])
        degree = offsets[verts + 1] - offsets[verts]
        work += int(degree.sum())
        if work > MAX_MATCH_WORK:
            raise ValueError(f"matching needs more than {MAX_MATCH_WORK} edge checks (many vertices share a "
                             "position)")
        dsum = np.cumsum(degree)
        lo = 0
        while lo < len(verts):  # the edges at these candidates, a bounded piece at a time
            hi = max(int(np.searchsorted(dsum, (dsum[lo - 1] if lo else 0) + _CHUNK, side="right")), lo + 1)
            at = _expand(offsets[verts[lo:hi]], degree[lo:hi])
            who = np.repeat(entry[lo:hi], degree[lo:hi])
            ok = ((mesh.vertices[other[at]] - far[who]) ** 2).sum(axis=1) <= tol * tol
            seams[eid[at[ok]]] = True
            hit[who[ok]] = True
            lo = hi
    return seams, hit[inverse.ravel()]


def load_seam_labels(mesh: Mesh, path: str | Path, rel_tol: float = MATCH_RELATIVE,
                     on_unmatched: str = "warn") -> np.ndarray:
    """Seams ``(E,)`` bool of ``mesh`` from the sidecar ``path``.

    Args:
        mesh: the mesh to label (any vertex order or triangulation of the geometry the sidecar was saved for).
        path: the sidecar file.
        rel_tol: endpoints match vertices within ``rel_tol`` x the mesh's bounding-box diagonal.
        on_unmatched: ``"warn"`` (a :class:`SeamLabelWarning` with the count and a few positions) or
            ``"error"`` (a :class:`SeamLabelError`) when some entries match no edge; none matching is always an
            error.
    """
    if on_unmatched not in ("warn", "error"):
        raise ValueError(f"on_unmatched must be 'warn' or 'error', got {on_unmatched!r}")
    path = Path(path)
    doc = _read_document(path)
    ends = _seam_positions(path, doc)
    lo, hi, diag = _bbox(mesh.vertices)
    tol = rel_tol * diag if diag > 0 else rel_tol
    try:
        seams, matched = match_seam_positions(mesh, ends, tol)
    except ValueError as exc:
        raise SeamLabelError(path, f"cannot be matched to {mesh.name}: {exc}") from None
    n_bad = int((~matched).sum())
    if n_bad:
        first = ", ".join(f"({a[0]:.6g}, {a[1]:.6g}, {a[2]:.6g})-({b[0]:.6g}, {b[1]:.6g}, {b[2]:.6g})"
                          for a, b in ends[~matched][:3])
        hint = ""
        box = doc.get("bbox") or {}
        try:
            saved_lo, saved_hi = np.asarray(box["min"], float), np.asarray(box["max"], float)
            if max(np.abs(saved_lo - lo).max(), np.abs(saved_hi - hi).max()) > tol:
                hint = (f"; it was saved for a mesh with bounding box {np.round(saved_lo, 6).tolist()}.."
                        f"{np.round(saved_hi, 6).tolist()}, this one ({mesh.name}) spans "
                        f"{np.round(lo, 6).tolist()}..{np.round(hi, 6).tolist()}")
        except (KeyError, TypeError, ValueError, OverflowError):
            pass
        problem = (f"{n_bad} of {len(ends)} seam edge(s) match no edge of {mesh.name} (e.g. {first}){hint}")
        if n_bad == len(ends) or on_unmatched == "error":
            raise SeamLabelError(path, problem)
        warnings.warn(f"{path}: {problem}; they are ignored", SeamLabelWarning, stacklevel=2)
    return seams


def labels_for(mesh: Mesh, sidecar: str | Path | None = None) -> np.ndarray | None:
    """The seam labels ``(E,)`` bool to train or evaluate on for ``mesh``.

    The sidecar labels when there is one (``sidecar``, or by default ``<mesh file>.seams.json`` beside
    ``mesh.name``), else the seams of the mesh's own UV map, else None. An explicitly named sidecar that does not
    exist is an error.
    """
    if sidecar is not None:
        return load_seam_labels(mesh, sidecar)
    # Only a mesh read from a file has a default sidecar (a generated mesh's name is not a path).
    if Path(mesh.name).is_file() and sidecar_path(mesh.name).is_file():
        return load_seam_labels(mesh, sidecar_path(mesh.name))
    if mesh.has_uvs:
        return mesh.uv_seams.copy()
    return None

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

import json
import math
import warnings
from pathlib import Path

import numpy as np
from scipy.spatial import cKDTree

from core.errors import MeshError
from core.io.atomic import atomic_write_json
from core.mesh import Mesh, check_edge_array, edge_ids

SCHEMA_VERSION = 1
FORMAT_NAME = "graphseam-seam-labels"
SIDECAR_SUFFIX = ".seams.json"
MATCH_RELATIVE = 1e-6
"""Default matching tolerance: endpoints within this fraction of the mesh's bounding-box diagonal."""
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
        text = path.read_text(encoding="utf-8")
    except FileNotFoundError:
        raise SeamLabelError(path, "seam label file not found") from None
    except OSError as exc:
        raise SeamLabelError(path, f"cannot read seam label file ({exc.strerror or exc})") from None
    except UnicodeDecodeError:
        raise SeamLabelError(path, "not a seam label file (not UTF-8 text)") from None
    try:
        doc = json.loads(text)
    except json.JSONDecodeError as exc:
        raise SeamLabelError(path, f"not a seam label file (invalid JSON at line {exc.lineno}: {exc.msg})") from None
    if not isinstance(doc, dict) or doc.get("format") != FORMAT_NAME:
        raise SeamLabelError(path, f"not a seam label file (expected \"format\": \"{FORMAT_NAME}\")")
    version = doc.get("schema_version")
    if not isinstance(version, int) or version < 1:
        raise SeamLabelError(path, f"bad schema_version {version!r}")
    if version > SCHEMA_VERSION:
        raise SeamLabelError(path, f"written by a newer GraphSeam (schema_version {version}; this version reads "
                                   f"up to {SCHEMA_VERSION})")
    return doc


def _seam_positions(path: Path, doc: dict) -> np.ndarray:
    seams = doc.get("seams")
    if not isinstance(seams, list):
        raise SeamLabelError(path, "\"seams\" must be a list of [x0, y0, z0, x1, y1, z1] entries")
    try:
        ends = np.asarray(seams, dtype=np.float64).reshape(len(seams), 6) if seams else np.zeros((0, 6))
    except (ValueError, TypeError):
        raise SeamLabelError(path, "\"seams\" must be a list of [x0, y0, z0, x1, y1, z1] entries "
                                   "(six numbers each)") from None
    if not np.isfinite(ends).all():
        raise SeamLabelError(path, "seam endpoint positions contain NaN or infinite values")
    return ends.reshape(-1, 2, 3)


def match_seam_positions(mesh: Mesh, ends: np.ndarray, tol: float) -> tuple[np.ndarray, np.ndarray]:
    """Mesh edges whose endpoints lie within ``tol`` of ``ends (S, 2, 3)``.

    Returns ``(seams (E,) bool, matched (S,) bool)``. Where several vertices share a position (a crack), every
    edge between candidate vertices is marked.
    """
    seams = np.zeros(mesh.n_edges, dtype=bool)
    matched = np.zeros(len(ends), dtype=bool)
    if len(ends) == 0 or mesh.n_vertices == 0:
        return seams, matched
    tree = cKDTree(mesh.vertices)
    cand_a = tree.query_ball_point(ends[:, 0], tol)
    cand_b = tree.query_ball_point(ends[:, 1], tol)
    entry, va, vb = [], [], []
    for s, (a_list, b_list) in enumerate(zip(cand_a, cand_b)):
        for a in a_list:
            for b in b_list:
                if a != b:
                    entry.append(s)
                    va.append(a)
                    vb.append(b)
    if entry:
        ids = edge_ids(mesh, np.column_stack([va, vb]))
        hit = ids >= 0
        seams[ids[hit]] = True
        matched[np.asarray(entry)[hit]] = True
    return seams, matched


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
    seams, matched = match_seam_positions(mesh, ends, tol)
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
        except (KeyError, TypeError, ValueError):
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

"""Seam edits as pure records, and the selection helpers that produce them.

An edit is ``SeamEdit(edge_ids, before, after)`` over the canonical edge index (:attr:`core.mesh.Mesh.edges`):
the edges it touches and their seam flags before and after. Applying or reverting an edit never mutates its
input; the app wraps each record as one undo step (one click, one path, one brush stroke).

Only manifold interior edges can be seams (see :attr:`core.mesh.EdgeTopology.interior`), so every constructor
here drops other edges and drops edges whose flag would not change: a no-op edit is ``None``.

Selection helpers work on the mesh's edge graph: :func:`shortest_path_edges` (Dijkstra on 3D edge length between
two vertices) and :func:`brush_edges` (edges whose both endpoints lie within a radius of a point, measured along
the surface edges or straight in space).
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
from scipy.sparse.csgraph import dijkstra

from core.errors import GraphSeamError
from core.mesh import Mesh, check_edge_array, vertex_graph
from core.mesh import edge_ids as edge_ids_of_pairs


class EditError(GraphSeamError):
    """An edit that cannot be made (unreachable vertices, labels of the wrong mesh, ...)."""


@dataclass(frozen=True, eq=False)
class SeamEdit:
    """One undoable change of seam labels.

    Attributes:
        edge_ids: ``(K,)`` int64 canonical edge ids, sorted and unique.
        before: ``(K,)`` bool seam flags of those edges before the edit.
        after: ``(K,)`` bool seam flags after the edit.
        label: what the edit was, for the undo menu ("add seam", "brush erase", ...).
    """

    edge_ids: np.ndarray
    before: np.ndarray
    after: np.ndarray
    label: str = "edit seams"

    def __post_init__(self):
        ids = np.asarray(self.edge_ids, dtype=np.int64).reshape(-1)
        before = np.asarray(self.before, dtype=bool).reshape(-1)
        after = np.asarray(self.after, dtype=bool).reshape(-1)
        if not (len(ids) == len(before) == len(after)):
            raise EditError(f"edit arrays differ in length: {len(ids)} edges, {len(before)} before, "
                            f"{len(after)} after")
        if len(ids) > 1 and np.any(np.diff(ids) <= 0):
            raise EditError("edit edge ids must be sorted and unique")
        for name, arr in (("edge_ids", ids), ("before", before), ("after", after)):
            arr.setflags(write=False)
            object.__setattr__(self, name, arr)

    def __len__(self) -> int:
        return len(self.edge_ids)

    @property
    def added(self) -> np.ndarray:
        """Edge ids that become seams."""
        return self.edge_ids[self.after & ~self.before]

    @property
    def removed(self) -> np.ndarray:
        """Edge ids that stop being seams."""
        return self.edge_ids[self.before & ~self.after]


def _check_labels(mesh: Mesh, labels: np.ndarray) -> np.ndarray:
    try:
        return check_edge_array(mesh, labels, "seam labels").astype(bool)
    except ValueError as exc:
        raise EditError(str(exc)) from None


def _check_ids(mesh: Mesh, edge_ids) -> np.ndarray:
    ids = np.unique(np.asarray(edge_ids, dtype=np.int64).reshape(-1))
    if len(ids) and (ids[0] < 0 or ids[-1] >= mesh.n_edges):
        raise EditError(f"edge ids must lie in [0, {mesh.n_edges}) for {mesh.name}, got {ids[0]}..{ids[-1]}")
    return ids


def set_edges(mesh: Mesh, labels: np.ndarray, edge_ids, value: bool, label: str | None = None) -> SeamEdit | None:
    """Edit that sets the seam flag of ``edge_ids`` to ``value``; ``None`` when nothing would change.

    Non-interior edges (boundary, non-manifold) are left out, since they can never be seams.
    """
    labels = _check_labels(mesh, labels)
    ids = _check_ids(mesh, edge_ids)
    ids = ids[mesh.topology.interior[ids]]
    ids = ids[labels[ids] != bool(value)]
    if len(ids) == 0:
        return None
    before = labels[ids]
    return SeamEdit(ids, before, ~before, label or ("add seams" if value else "erase seams"))


def toggle_edges(mesh: Mesh, labels: np.ndarray, edge_ids, label: str = "toggle seams") -> SeamEdit | None:
    """Edit that flips the seam flag of each interior edge in ``edge_ids``."""
    labels = _check_labels(mesh, labels)
    ids = _check_ids(mesh, edge_ids)
    ids = ids[mesh.topology.interior[ids]]
    if len(ids) == 0:
        return None
    before = labels[ids]
    return SeamEdit(ids, before, ~before, label)


def replace_labels(mesh: Mesh, labels: np.ndarray, new_labels: np.ndarray,
                   label: str = "replace seams") -> SeamEdit | None:
    """Edit that turns ``labels`` into ``new_labels`` (restricted to interior edges), e.g. "accept prediction"."""
    labels = _check_labels(mesh, labels)
    new_labels = _check_labels(mesh, new_labels) & mesh.topology.interior
    ids = np.flatnonzero(labels != new_labels)
    if len(ids) == 0:
        return None
    return SeamEdit(ids, labels[ids], new_labels[ids], label)


def apply(labels: np.ndarray, edit: SeamEdit | None) -> np.ndarray:
    """Labels ``(E,)`` bool after ``edit`` (a new array; the input is not modified)."""
    out = np.array(labels, dtype=bool, copy=True)
    if edit is not None and len(edit):
        _check_range(out, edit)
        out[edit.edge_ids] = edit.after
    return out


def revert(labels: np.ndarray, edit: SeamEdit | None) -> np.ndarray:
    """Labels ``(E,)`` bool with ``edit`` undone (a new array; the input is not modified)."""
    out = np.array(labels, dtype=bool, copy=True)
    if edit is not None and len(edit):
        _check_range(out, edit)
        out[edit.edge_ids] = edit.before
    return out


def _check_range(labels: np.ndarray, edit: SeamEdit) -> None:
    if edit.edge_ids[-1] >= len(labels):
        raise EditError(f"edit touches edge {edit.edge_ids[-1]} but the labels have only {len(labels)} edges")


def merge(edits, label: str | None = None) -> SeamEdit | None:
    """One edit equal to applying ``edits`` in order (a brush stroke made of many dabs becomes one undo step).

    Each edge keeps its flag from before the first edit that touched it and its flag after the last one; edges that
    end where they started are dropped.
    """
    edits = [e for e in edits if e is not None and len(e)]
    if not edits:
        return None
    ids = np.concatenate([e.edge_ids for e in edits])
    before = np.concatenate([e.before for e in edits])
    after = np.concatenate([e.after for e in edits])
    order = np.argsort(ids, kind="stable")
    ids, before, after = ids[order], before[order], after[order]
    uniq, first = np.unique(ids, return_index=True)
    last = np.r_[first[1:], len(ids)] - 1
    b, a = before[first], after[last]
    keep = b != a
    if not keep.any():
        return None
    return SeamEdit(uniq[keep], b[keep], a[keep], label or edits[-1].label)


def shortest_path_edges(mesh: Mesh, source: int, target: int, weights: np.ndarray | None = None) -> np.ndarray:
    """Canonical edge ids ``(K,)`` along a shortest path from vertex ``source`` to vertex ``target``.

    Paths follow mesh edges weighted by 3D length (or ``weights (E,)``, which must be positive). The ids come in
    path order from ``source``. Raises :class:`EditError` when the vertices are not connected or out of range.
    """
    n = mesh.n_vertices
    for v in (source, target):
        if not 0 <= int(v) < n:
            raise EditError(f"vertex {v} is out of range (the mesh {mesh.name} has {n} vertices)")
    source, target = int(source), int(target)
    if source == target:
        return np.zeros(0, dtype=np.int64)
    w = mesh.edge_lengths if weights is None else check_edge_array(mesh, weights, "weights").astype(np.float64)
    # A zero-length edge would vanish from the sparse graph; keep it traversable.
    w = np.maximum(w, 1e-12)
    graph = vertex_graph(mesh, w)
    dist, pred = dijkstra(graph, directed=False, indices=source, return_predecessors=True)
    if not np.isfinite(dist[target]):
        raise EditError(f"vertices {source} and {target} of {mesh.name} are not connected by mesh edges")
    path = [target]
    while path[-1] != source:
        path.append(int(pred[path[-1]]))
    path.reverse()
    pairs = np.column_stack([path[:-1], path[1:]])
    return edge_ids_of_pairs(mesh, pairs)


def vertex_distances(mesh: Mesh, center_vertex: int, radius: float, metric: str = "geodesic") -> np.ndarray:
    """Distance ``(V,)`` float64 of every vertex from ``center_vertex`` (``inf`` beyond ``radius`` for geodesic).

    ``metric`` is ``"geodesic"`` (shortest path along mesh edges, 3D edge lengths) or ``"euclidean"``.
    """
    if not 0 <= int(center_vertex) < mesh.n_vertices:
        raise EditError(f"vertex {center_vertex} is out of range (the mesh {mesh.name} has {mesh.n_vertices} "
                        f"vertices)")
    if metric == "geodesic":
        graph = vertex_graph(mesh, np.maximum(mesh.edge_lengths, 1e-12))
        return dijkstra(graph, directed=False, indices=int(center_vertex), limit=float(radius))
    if metric == "euclidean":
        return np.linalg.norm(mesh.vertices - mesh.vertices[int(center_vertex)], axis=1)
    raise EditError(f"unknown brush metric {metric!r} (use 'geodesic' or 'euclidean')")


def brush_edges(mesh: Mesh, center_vertex: int, radius: float, metric: str = "geodesic") -> np.ndarray:
    """Canonical edge ids ``(K,)`` sorted, whose both endpoints lie within ``radius`` of ``center_vertex``.

    A radius smaller than every incident edge selects nothing.
    """
    if not radius >= 0:
        raise EditError(f"brush radius must be >= 0, got {radius}")
    inside = vertex_distances(mesh, center_vertex, radius, metric) <= radius
    e = mesh.edges
    return np.flatnonzero(inside[e[:, 0]] & inside[e[:, 1]]).astype(np.int64)


def nearest_vertex(mesh: Mesh, point, face: int | None = None) -> int:
    """The vertex closest to ``point (3,)``: among ``face``'s three corners when given, else among all vertices."""
    point = np.asarray(point, dtype=np.float64).reshape(3)
    if face is not None:
        corners = mesh.faces[int(face)]
        return int(corners[np.argmin(np.linalg.norm(mesh.vertices[corners] - point, axis=1))])
    return int(np.argmin(np.linalg.norm(mesh.vertices - point, axis=1)))

"""The triangle mesh and its one canonical edge index.

Every per-edge array in GraphSeam (seam labels, seam probabilities, Steiner weights, picked edges in the app) is
indexed by :attr:`EdgeTopology.edges`: the sorted unique vertex pairs ``(i, j)`` with ``i < j``, in lexicographic
order. Other conventions are converted at the boundary, one function each:

- libigl cut flags (``C[f, k]`` marks the edge ``F[f, k] -> F[f, (k+1) % 3]``): :func:`seams_to_cut_flags`;
- the dual (line) graph: :mod:`core.learn.dual`;
- face-corner UVs to seams: :func:`seams_from_corner_uvs`.
"""

from __future__ import annotations

from dataclasses import dataclass, field, replace
from functools import cached_property

import numpy as np
import scipy.sparse as sp
from scipy.sparse.csgraph import connected_components

from core import geometry

UV_TOLERANCE = 1e-5
"""Max-norm distance under which two UV values are the same point (see shared data README)."""


@dataclass(frozen=True, eq=False)
class EdgeTopology:
    """Derived edge topology of a triangle mesh, computed once per mesh.

    Attributes:
        edges: ``(E, 2)`` int64, sorted unique vertex pairs, ``edges[:, 0] < edges[:, 1]``.
        face_edges: ``(F, 3)`` int64, ``face_edges[f, k]`` is the edge ``faces[f, k] -> faces[f, (k+1) % 3]``.
        edge_face_count: ``(E,)`` int64, faces incident to each edge.
        incidence_ptr, incidence_face, incidence_corner: CSR list of (face, corner k) incidences per edge,
            ``incidence_ptr`` of shape ``(E+1,)``.
    """

    edges: np.ndarray
    face_edges: np.ndarray
    edge_face_count: np.ndarray
    incidence_ptr: np.ndarray
    incidence_face: np.ndarray
    incidence_corner: np.ndarray

    @property
    def n_edges(self) -> int:
        return len(self.edges)

    @cached_property
    def boundary(self) -> np.ndarray:
        """``(E,)`` bool: edges with exactly one incident face."""
        return self.edge_face_count == 1

    @cached_property
    def nonmanifold(self) -> np.ndarray:
        """``(E,)`` bool: edges with more than two incident faces."""
        return self.edge_face_count > 2

    @cached_property
    def interior(self) -> np.ndarray:
        """``(E,)`` bool: manifold interior edges (exactly two faces), the only edges that can be seams.

        Non-manifold edges are never labelled seams and never join shells: flattening must split them anyway.
        """
        return self.edge_face_count == 2

    @cached_property
    def edge_faces(self) -> np.ndarray:
        """``(E, 2)`` int64: the first two incident faces of each edge, ``-1`` where missing."""
        out = np.full((self.n_edges, 2), -1, dtype=np.int64)
        start = self.incidence_ptr[:-1]
        out[:, 0] = self.incidence_face[start]
        has2 = self.edge_face_count >= 2
        out[has2, 1] = self.incidence_face[start[has2] + 1]
        return out


def build_edge_topology(faces: np.ndarray) -> EdgeTopology:
    """Canonical edge index of a triangle list ``faces`` ``(F, 3)``."""
    faces = np.asarray(faces, dtype=np.int64)
    n_faces = len(faces)
    a = faces.reshape(-1)
    b = np.roll(faces, -1, axis=1).reshape(-1)
    lo = np.minimum(a, b)
    hi = np.maximum(a, b)
    if n_faces == 0:
        empty = np.zeros(0, dtype=np.int64)
        return EdgeTopology(np.zeros((0, 2), np.int64), np.zeros((0, 3), np.int64), empty,
                            np.zeros(1, np.int64), empty, empty)
    n_v = int(faces.max()) + 1
    key = lo * n_v + hi
    unique_keys, inverse, counts = np.unique(key, return_inverse=True, return_counts=True)
    edges = np.stack([unique_keys // n_v, unique_keys % n_v], axis=1).astype(np.int64)
    face_edges = inverse.reshape(n_faces, 3).astype(np.int64)
    order = np.argsort(inverse, kind="stable")
    ptr = np.zeros(len(edges) + 1, dtype=np.int64)
    np.cumsum(counts, out=ptr[1:])
    return EdgeTopology(
        edges=edges,
        face_edges=face_edges,
        edge_face_count=counts.astype(np.int64),
        incidence_ptr=ptr,
        incidence_face=(order // 3).astype(np.int64),
        incidence_corner=(order % 3).astype(np.int64),
    )


def _frozen(array: np.ndarray) -> np.ndarray:
    """A read-only view of ``array``. Every cache of a :class:`Mesh` (topology, areas, seams) assumes its arrays
    never change, so the mesh holds views that refuse writes; a view rather than freezing ``array`` itself, so a
    caller's own buffer stays writeable, and rather than a copy, which would double a large mesh's memory."""
    view = array.view()
    view.setflags(write=False)
    return view


@dataclass(frozen=True, eq=False)
class Mesh:
    """A triangle mesh with optional face-corner UVs and face groups.

    Attributes:
        vertices: ``(V, 3)`` float64 positions.
        faces: ``(F, 3)`` int64 vertex indices, counter-clockwise.
        corner_uvs: ``(F, 3, 2)`` float64 UV of each face corner, or ``None`` (no UV map).
        face_group: ``(F,)`` int32 index into ``group_names`` (all 0 when the file had no groups).
        group_names: names of the face groups.
        diagonal_corners: ``(F, 3)`` bool, True where the corner edge ``faces[f, k] -> faces[f, k+1]`` was added
            when a polygon was triangulated (such edges are never seams and are not polygon edges).
        name: where the mesh came from (file path or a generator's name), used in messages.

    The arrays are read-only (writing into them raises ``ValueError``): build a new mesh instead, e.g. with
    :meth:`with_vertices`.
    """

    vertices: np.ndarray
    faces: np.ndarray
    corner_uvs: np.ndarray | None = None
    face_group: np.ndarray | None = None
    group_names: tuple[str, ...] = ("default",)
    diagonal_corners: np.ndarray | None = None
    name: str = "mesh"
    metadata: dict = field(default_factory=dict)

    def __post_init__(self):
        object.__setattr__(self, "vertices", _frozen(np.ascontiguousarray(self.vertices, dtype=np.float64)))
        object.__setattr__(self, "faces", _frozen(np.ascontiguousarray(self.faces, dtype=np.int64)))
        if self.face_group is None:
            object.__setattr__(self, "face_group", np.zeros(len(self.faces), dtype=np.int32))
        object.__setattr__(self, "face_group", _frozen(np.asarray(self.face_group)))
        if self.diagonal_corners is None:
            object.__setattr__(self, "diagonal_corners", np.zeros(self.faces.shape, dtype=bool))
        object.__setattr__(self, "diagonal_corners", _frozen(np.asarray(self.diagonal_corners)))
        if self.corner_uvs is not None:
            object.__setattr__(self, "corner_uvs", _frozen(np.asarray(self.corner_uvs, dtype=np.float64)))

    @property
    def n_vertices(self) -> int:
        return len(self.vertices)

    @property
    def n_faces(self) -> int:
        return len(self.faces)

    @cached_property
    def topology(self) -> EdgeTopology:
        return build_edge_topology(self.faces)

    @property
    def edges(self) -> np.ndarray:
        """``(E, 2)`` the canonical edge index."""
        return self.topology.edges

    @property
    def n_edges(self) -> int:
        return self.topology.n_edges

    @cached_property
    def diagonal_edges(self) -> np.ndarray:
        """``(E,)`` bool: edges added by triangulating polygons."""
        out = np.zeros(self.n_edges, dtype=bool)
        out[self.topology.face_edges[self.diagonal_corners]] = True
        return out

    @property
    def n_polygon_edges(self) -> int:
        """Edges of the polygons as the file had them (triangulation diagonals not counted)."""
        return int(self.n_edges - self.diagonal_edges.sum())

    @property
    def has_uvs(self) -> bool:
        return self.corner_uvs is not None

    @cached_property
    def uv_seams(self) -> np.ndarray:
        """``(E,)`` bool seams of the mesh's own UV map (all False without UVs)."""
        if self.corner_uvs is None:
            return np.zeros(self.n_edges, dtype=bool)
        return seams_from_corner_uvs(self, self.corner_uvs)

    @cached_property
    def face_areas(self) -> np.ndarray:
        """``(F,)`` float64 face areas (:func:`core.geometry.face_areas`)."""
        return geometry.face_areas(self.vertices, self.faces)

    @cached_property
    def edge_lengths(self) -> np.ndarray:
        """``(E,)`` float64 lengths of the canonical edges (:func:`core.geometry.edge_lengths`)."""
        return geometry.edge_lengths(self.vertices, self.edges)

    @cached_property
    def mean_edge_length(self) -> float:
        return float(self.edge_lengths.mean()) if self.n_edges else 0.0

    def with_vertices(self, vertices: np.ndarray, name: str | None = None) -> "Mesh":
        """Same topology, UVs and groups with new positions (labels carry over unchanged)."""
        return replace(self, vertices=vertices, name=name or self.name, metadata=dict(self.metadata))

    def without_uvs(self) -> "Mesh":
        return replace(self, corner_uvs=None, metadata=dict(self.metadata))

    def __repr__(self) -> str:
        return f"Mesh({self.name!r}, V={self.n_vertices}, F={self.n_faces}, E={self.n_edges}, uvs={self.has_uvs})"


def seams_from_corner_uvs(mesh: Mesh, corner_uvs: np.ndarray, tol: float = UV_TOLERANCE) -> np.ndarray:
    """Seam labels ``(E,)`` bool from face-corner UVs ``(F, 3, 2)``, compared by value.

    A manifold interior edge is a seam when its two faces give either endpoint UV values that differ by more than
    ``tol`` (max norm). Boundary and non-manifold edges are never seams (see :attr:`EdgeTopology.interior`).
    """
    topo = mesh.topology
    corner_uvs = np.asarray(corner_uvs, dtype=np.float64)
    if corner_uvs.shape != (mesh.n_faces, 3, 2):
        raise ValueError(f"corner_uvs must have shape ({mesh.n_faces}, 3, 2), got {corner_uvs.shape}")
    f = topo.incidence_face
    k = topo.incidence_corner
    start_v = mesh.faces[f, k]
    uv_a = corner_uvs[f, k]
    uv_b = corner_uvs[f, (k + 1) % 3]
    # Order each incidence's pair of UVs as (uv at edges[e,0], uv at edges[e,1]).
    edge_of_inc = np.repeat(np.arange(topo.n_edges), topo.edge_face_count)
    flip = start_v != topo.edges[edge_of_inc, 0]
    uv_lo = np.where(flip[:, None], uv_b, uv_a)
    uv_hi = np.where(flip[:, None], uv_a, uv_b)
    first = topo.incidence_ptr[:-1][edge_of_inc]
    diff = np.maximum(np.abs(uv_lo - uv_lo[first]).max(axis=1), np.abs(uv_hi - uv_hi[first]).max(axis=1))
    differs = diff > tol
    seams = np.zeros(topo.n_edges, dtype=bool)
    np.logical_or.at(seams, edge_of_inc, differs)
    seams &= topo.interior
    return seams


def seams_to_cut_flags(mesh: Mesh, seams: np.ndarray) -> np.ndarray:
    """libigl ``cut_mesh`` flags ``(F, 3)`` from seams ``(E,)``: ``C[f,k]`` marks edge ``F[f,k] -> F[f,k+1]``."""
    seams = check_edge_array(mesh, seams, "seams").astype(bool)
    return seams[mesh.topology.face_edges]


def check_edge_array(mesh: Mesh, values: np.ndarray, what: str = "edge array") -> np.ndarray:
    """Validate that ``values`` is one entry per canonical edge; returns it as an array."""
    values = np.asarray(values)
    if values.shape != (mesh.n_edges,):
        raise ValueError(f"{what} must have shape ({mesh.n_edges},) (one per canonical edge of {mesh.name}), "
                         f"got {values.shape}")
    return values


def face_adjacency(mesh: Mesh, cut: np.ndarray | None = None) -> sp.csr_matrix:
    """Face graph ``(F, F)``: faces joined across interior edges not in ``cut`` (``(E,)`` bool)."""
    topo = mesh.topology
    keep = topo.interior.copy()
    if cut is not None:
        keep &= ~check_edge_array(mesh, cut, "cut").astype(bool)
    # Join every incidence of a kept edge to the edge's first incident face.
    edge_of_inc = np.repeat(np.arange(topo.n_edges), topo.edge_face_count)
    first_face = topo.incidence_face[topo.incidence_ptr[:-1]][edge_of_inc]
    sel = keep[edge_of_inc] & (topo.incidence_face != first_face)
    rows = first_face[sel]
    cols = topo.incidence_face[sel]
    n = mesh.n_faces
    data = np.ones(len(rows), dtype=np.int8)
    return sp.coo_matrix((data, (rows, cols)), shape=(n, n)).tocsr()


def shell_labels(mesh: Mesh, seams: np.ndarray) -> tuple[int, np.ndarray]:
    """Shells: faces connected across non-seam interior edges. Returns ``(count, (F,) int64 shell id)``."""
    if mesh.n_faces == 0:
        return 0, np.zeros(0, dtype=np.int64)
    n, labels = connected_components(face_adjacency(mesh, seams), directed=False)
    return int(n), labels.astype(np.int64)


def mesh_components(mesh: Mesh) -> tuple[int, np.ndarray]:
    """Connected components of the surface: faces joined through shared vertices. Returns ``(count, (F,) id)``."""
    if mesh.n_faces == 0:
        return 0, np.zeros(0, dtype=np.int64)
    _, vertex_label = connected_components(vertex_graph(mesh), directed=False)
    _, face_label = np.unique(vertex_label[mesh.faces[:, 0]], return_inverse=True)
    return int(face_label.max()) + 1, face_label.astype(np.int64)


def vertex_edge_adjacency(mesh: Mesh) -> sp.csr_matrix:
    """Incidence matrix ``(V, E)``: 1 where vertex ``v`` is an endpoint of edge ``e``."""
    e = mesh.edges
    n_e = len(e)
    rows = e.reshape(-1)
    cols = np.repeat(np.arange(n_e), 2)
    return sp.csr_matrix((np.ones(2 * n_e, dtype=np.float32), (rows, cols)), shape=(mesh.n_vertices, n_e))


def vertex_graph(mesh: Mesh, weights: np.ndarray | None = None) -> sp.csr_matrix:
    """Symmetric vertex adjacency ``(V, V)`` along mesh edges, with optional per-edge ``weights``."""
    e = mesh.edges
    w = np.ones(len(e)) if weights is None else check_edge_array(mesh, weights, "weights").astype(np.float64)
    n = mesh.n_vertices
    m = sp.coo_matrix((np.r_[w, w], (np.r_[e[:, 0], e[:, 1]], np.r_[e[:, 1], e[:, 0]])), shape=(n, n))
    return m.tocsr()


def edge_ids(mesh: Mesh, pairs: np.ndarray) -> np.ndarray:
    """Canonical edge id of each vertex pair ``(K, 2)`` (either order); ``-1`` where the pair is not an edge."""
    pairs = np.asarray(pairs, dtype=np.int64).reshape(-1, 2)
    lo, hi = pairs.min(axis=1), pairs.max(axis=1)
    n_v = max(mesh.n_vertices, 1)
    keys = mesh.edges[:, 0] * n_v + mesh.edges[:, 1]
    q = lo * n_v + hi
    pos = np.searchsorted(keys, q)
    pos = np.clip(pos, 0, max(len(keys) - 1, 0))
    found = (len(keys) > 0) & (keys[pos] == q) if len(keys) else np.zeros(len(q), dtype=bool)
    return np.where(found, pos, -1)

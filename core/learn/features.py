"""Input features of the seam network: a registry of vertex and edge features.

A dual node stands for one mesh edge ``(a, b)``. Its input is ``[vertex(a) || vertex(b) || edge]``: the chosen
vertex features at both endpoints, in the node's endpoint order, then symmetric per-edge features. Features are
chosen by name through :class:`core.learn.config.FeatureConfig`; add one with :func:`register_vertex_feature` or
:func:`register_edge_feature`.

Registered vertex features (per vertex, ``(V, d)``):
- ``position`` (3): coordinates centred on the bounding-box centre and divided by the largest half extent, so
  every mesh lies in ``[-1, 1]^3`` whatever its units.
- ``normal`` (3): unit area-weighted vertex normal.
- ``position_fourier`` (36): ``sin`` and ``cos`` of ``2^k π p`` for ``k = 0..5`` of each normalized coordinate
  ``p``: a positional encoding that lets a small network draw sharp position-dependent boundaries in few steps
  (useful when a family of meshes shares one pose and seam layout, e.g. generated bodies).
- ``gaussian_curvature`` (1): discrete Gaussian curvature made dimensionless. The angle defect of vertex ``v``
  (``2π - Σ angles``, ``π - Σ angles`` on the boundary) divided by its barycentric area ``A_v`` is the curvature
  ``K_v`` (units 1/length²); multiplying by the squared mean edge length ``l̄²`` removes the units, so scaling a
  mesh leaves it unchanged, and ``asinh`` tames the spikes at cone points: ``asinh(K_v * l̄²)``.

Registered edge features (per edge, ``(E, d)``, independent of endpoint order):
- ``dihedral`` (1): signed dihedral angle over π: 0 flat, positive convex, negative concave (0 on boundary and
  non-manifold edges).
- ``length_ratio`` (1): edge length over the mesh's mean edge length.
- ``boundary`` (1): 1 on boundary edges, else 0.
- ``direction`` (6): the edge's unit direction ``d`` as the sign-free products ``(dx², dy², dz², √2 dx dy,
  √2 dx dz, √2 dy dz)`` (the entries of ``d dᵀ``), so both endpoint orders give the same value. On a family that
  shares one pose it tells an edge running along a seam line from one crossing it.
- ``straightness`` (2): at each endpoint, how straight the edge's best continuation is: ``max -cos`` of the angle
  to any other edge at that vertex (1: a collinear continuation exists, -1: none), sorted low then high. Seam
  chains are smooth polylines; the edges beside them meet them at an angle.
"""

from __future__ import annotations

from typing import Callable

import numpy as np

from core import geometry
from core.errors import GraphSeamError
from core.mesh import Mesh

FeatureFn = Callable[[Mesh], np.ndarray]

VERTEX_FEATURES: dict[str, tuple[int, FeatureFn]] = {}
EDGE_FEATURES: dict[str, tuple[int, FeatureFn]] = {}


def register_vertex_feature(name: str, dim: int):
    """Decorator: register ``fn(mesh) -> (V, dim)`` as vertex feature ``name``."""
    def deco(fn: FeatureFn) -> FeatureFn:
        VERTEX_FEATURES[name] = (dim, fn)
        return fn
    return deco


def register_edge_feature(name: str, dim: int):
    """Decorator: register ``fn(mesh) -> (E, dim)`` (symmetric in the endpoints) as edge feature ``name``."""
    def deco(fn: FeatureFn) -> FeatureFn:
        EDGE_FEATURES[name] = (dim, fn)
        return fn
    return deco


def check_feature_names(vertex_names, edge_names) -> None:
    """Raise :class:`GraphSeamError` naming any feature that is not registered."""
    for names, table, kind in ((vertex_names, VERTEX_FEATURES, "vertex"), (edge_names, EDGE_FEATURES, "edge")):
        for n in names:
            if n not in table:
                raise GraphSeamError(f"unknown {kind} feature {n!r}; registered: {', '.join(sorted(table))}")
    if not vertex_names and not edge_names:
        raise GraphSeamError("at least one feature is needed")


def feature_dim(config) -> int:
    """Width of a dual node's input for a :class:`~core.learn.config.FeatureConfig`."""
    return (2 * sum(VERTEX_FEATURES[n][0] for n in config.vertex)
            + sum(EDGE_FEATURES[n][0] for n in config.edge))


# ----------------------------------------------------------------------------------------------- vertex features

@register_vertex_feature("position", 3)
def normalized_positions(mesh: Mesh) -> np.ndarray:
    v = mesh.vertices
    lo, hi = v.min(axis=0), v.max(axis=0)
    half = float((hi - lo).max()) / 2.0
    return (v - (lo + hi) / 2.0) / (half if half > 0 else 1.0)


FOURIER_OCTAVES = 6


@register_vertex_feature("position_fourier", 6 * FOURIER_OCTAVES)
def fourier_positions(mesh: Mesh) -> np.ndarray:
    p = normalized_positions(mesh)
    freq = np.pi * 2.0 ** np.arange(FOURIER_OCTAVES)
    angles = (p[:, :, None] * freq).reshape(len(p), -1)
    return np.concatenate([np.sin(angles), np.cos(angles)], axis=1)


@register_vertex_feature("normal", 3)
def vertex_normals(mesh: Mesh) -> np.ndarray:
    """``(V, 3)`` unit area-weighted vertex normals (zero where undefined): :func:`core.geometry.vertex_normals`."""
    return geometry.vertex_normals(mesh.vertices, mesh.faces)


def corner_angles(mesh: Mesh) -> np.ndarray:
    """Interior angle ``(F, 3)`` of each face corner, in radians."""
    p = mesh.vertices[mesh.faces]
    out = np.empty((mesh.n_faces, 3))
    for k in range(3):
        u = p[:, (k + 1) % 3] - p[:, k]
        w = p[:, (k + 2) % 3] - p[:, k]
        out[:, k] = np.arctan2(np.linalg.norm(np.cross(u, w), axis=1), np.einsum("ij,ij->i", u, w))
    return out


def angle_defect(mesh: Mesh) -> np.ndarray:
    """``(V,)`` angle defect: ``2π - Σ angles`` at interior vertices, ``π - Σ angles`` at boundary vertices."""
    total = np.bincount(mesh.faces.reshape(-1), weights=corner_angles(mesh).reshape(-1), minlength=mesh.n_vertices)
    full = np.full(mesh.n_vertices, 2 * np.pi)
    on_boundary = np.zeros(mesh.n_vertices, dtype=bool)
    on_boundary[mesh.edges[mesh.topology.boundary].reshape(-1)] = True
    full[on_boundary] = np.pi
    return full - total


@register_vertex_feature("gaussian_curvature", 1)
def scaled_gaussian_curvature(mesh: Mesh) -> np.ndarray:
    area = np.bincount(mesh.faces.reshape(-1), weights=np.repeat(mesh.face_areas / 3.0, 3),
                       minlength=mesh.n_vertices)
    k = angle_defect(mesh) / np.where(area > 0, area, np.inf)
    return np.arcsinh(k * mesh.mean_edge_length ** 2)[:, None]


# ------------------------------------------------------------------------------------------------- edge features

@register_edge_feature("dihedral", 1)
def signed_dihedral(mesh: Mesh) -> np.ndarray:
    topo = mesh.topology
    out = np.zeros(mesh.n_edges)
    ok = topo.interior
    f1, f2 = topo.edge_faces[ok, 0], topo.edge_faces[ok, 1]
    fn = geometry.unit_face_normals(mesh.vertices, mesh.faces)
    cos = np.clip(np.einsum("ij,ij->i", fn[f1], fn[f2]), -1.0, 1.0)
    angle = np.arccos(cos)
    # Convex when face 2's far vertex lies behind face 1's plane.
    far = mesh.vertices[mesh.faces[f2]].sum(axis=1) - mesh.vertices[mesh.edges[ok]].sum(axis=1)
    side = np.einsum("ij,ij->i", fn[f1], far - mesh.vertices[mesh.edges[ok, 0]])
    out[ok] = np.where(side > 0, -angle, angle) / np.pi
    return out[:, None]


@register_edge_feature("length_ratio", 1)
def length_ratio(mesh: Mesh) -> np.ndarray:
    mean = mesh.mean_edge_length
    return (mesh.edge_lengths / (mean if mean > 0 else 1.0))[:, None]


@register_edge_feature("boundary", 1)
def boundary_flag(mesh: Mesh) -> np.ndarray:
    return mesh.topology.boundary.astype(np.float64)[:, None]


@register_edge_feature("direction", 6)
def direction_products(mesh: Mesh) -> np.ndarray:
    d = mesh.vertices[mesh.edges[:, 1]] - mesh.vertices[mesh.edges[:, 0]]
    d = d / np.maximum(np.linalg.norm(d, axis=1, keepdims=True), 1e-300)
    r2 = np.sqrt(2.0)
    return np.stack([d[:, 0] ** 2, d[:, 1] ** 2, d[:, 2] ** 2,
                     r2 * d[:, 0] * d[:, 1], r2 * d[:, 0] * d[:, 2], r2 * d[:, 1] * d[:, 2]], axis=1)


@register_edge_feature("straightness", 2)
def straightness(mesh: Mesh) -> np.ndarray:
    e = mesh.edges
    d = mesh.vertices[e[:, 1]] - mesh.vertices[e[:, 0]]
    d = d / np.maximum(np.linalg.norm(d, axis=1, keepdims=True), 1e-300)
    # Half-edges leaving each vertex: (vertex, edge id, unit direction away from the vertex).
    vert = np.concatenate([e[:, 0], e[:, 1]])
    eid = np.concatenate([np.arange(len(e)), np.arange(len(e))])
    out_dir = np.concatenate([d, -d])
    order = np.argsort(vert, kind="stable")
    vert, eid, out_dir = vert[order], eid[order], out_dir[order]
    starts = np.searchsorted(vert, np.arange(mesh.n_vertices))
    ends = np.searchsorted(vert, np.arange(mesh.n_vertices), side="right")
    # Every ordered pair of half-edges at the same vertex (valences are small: about 6x the half-edges).
    rep = (ends - starts)[vert]
    owner = np.repeat(np.arange(len(vert)), rep)
    partner = np.repeat(starts[vert], rep) + np.arange(rep.sum()) - np.repeat(np.cumsum(rep) - rep, rep)
    keep = owner != partner
    owner, partner = owner[keep], partner[keep]
    straight = -np.einsum("ij,ij->i", out_dir[owner], out_dir[partner])
    best = np.full(len(vert), -1.0)
    np.maximum.at(best, owner, straight)
    per_end = np.full((len(e), 2), -1.0)
    first = order < len(e)  # half-edge came from endpoint 0
    per_end[eid[first], 0] = best[first]
    per_end[eid[~first], 1] = best[~first]
    return np.sort(per_end, axis=1)


# ---------------------------------------------------------------------------------------------------- assembling

def vertex_feature_matrix(mesh: Mesh, names) -> np.ndarray:
    """``(V, d)`` float32: the named vertex features side by side."""
    parts = [np.asarray(VERTEX_FEATURES[n][1](mesh), dtype=np.float32).reshape(mesh.n_vertices, -1) for n in names]
    return np.concatenate(parts, axis=1) if parts else np.zeros((mesh.n_vertices, 0), np.float32)


def edge_feature_matrix(mesh: Mesh, names) -> np.ndarray:
    """``(E, d)`` float32: the named symmetric edge features side by side."""
    parts = [np.asarray(EDGE_FEATURES[n][1](mesh), dtype=np.float32).reshape(mesh.n_edges, -1) for n in names]
    return np.concatenate(parts, axis=1) if parts else np.zeros((mesh.n_edges, 0), np.float32)


def node_features(mesh: Mesh, config, endpoints: np.ndarray, node_edge: np.ndarray) -> np.ndarray:
    """``(N, d)`` float32 inputs of dual nodes.

    Args:
        config: a :class:`~core.learn.config.FeatureConfig`.
        endpoints: ``(N, 2)`` vertex ids of each node's edge in the node's order.
        node_edge: ``(N,)`` canonical edge id of each node.
    """
    vf = vertex_feature_matrix(mesh, config.vertex)
    ef = edge_feature_matrix(mesh, config.edge)
    out = np.concatenate([vf[endpoints[:, 0]], vf[endpoints[:, 1]], ef[node_edge]], axis=1)
    if not np.isfinite(out).all():
        raise GraphSeamError(f"{mesh.name}: features contain NaN or infinite values (degenerate geometry?)")
    return out


def edge_features(mesh: Mesh, config, endpoints: np.ndarray | None = None) -> np.ndarray:
    """``(E, d)`` float32 features of the canonical edges, endpoints in ``endpoints`` order (default: sorted)."""
    endpoints = mesh.edges if endpoints is None else np.asarray(endpoints)
    return node_features(mesh, config, endpoints, np.arange(mesh.n_edges))

"""Distortion-bounded shells: extra cuts placed where a flattened shell stretches most.

A shell *exceeds the bound* when its area distortion is above ``area``, its angle distortion above ``angle`` or it
holds a flipped or zero-area UV face (the per-shell figures of :mod:`core.uv.distortion`). Such a shell gets one cut
per round: the cheapest path from its boundary to its most distorted interior vertex, where an edge costs its 3D
length, less where the faces beside it stretch (so the cut runs along the highest-stretch path, as in the
iterative cutting of geometry images and in the spirit of OptCuts' boundary extension), and less again where the
seam model scored the edge as a likely seam. The shell is then flattened again and measured; rounds go on while a
shell exceeds the bound, up to ``rounds``. A cut from the boundary to an interior vertex keeps the shell a disc and
adds no shell. Only the shells that exceeded the bound are flattened again.
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import TYPE_CHECKING

import numpy as np
import scipy.sparse as sp
from scipy.sparse.csgraph import connected_components, dijkstra

from core.arrays import unique
from core.uv.disc_cuts import edge_graph, priced
from core.uv.distortion import face_distortion, shell_figures

if TYPE_CHECKING:
    from core.uv.cut import CutMesh

MAX_DISTORTION = 0.15
"""Default ``UnwrapOptions.max_distortion``: the bound on each shell's area distortion (bench/results/all_meshes.md)."""
ANGLE_PER_AREA = 2.0
"""Default angle-distortion bound, as a multiple of the area bound (0.3 for the default 0.15)."""
DISTORTION_ROUNDS = 16
"""At most this many rounds of distortion cuts."""
MAX_PATHS = 4
"""At most this many paths per shell and round: ``floor(excess)`` (the excess over the bound, see
:func:`shell_excess`), so a shell far over the bound gets several cuts at once."""
SPLIT_NORMAL_WEIGHT = 10.0
"""How much a face's normal turning away from a seed's raises its cost in :func:`split_in_two`."""
PROBABILITY_DISCOUNT = 0.75
"""An edge the model gives seam probability p costs ``1 - PROBABILITY_DISCOUNT * p`` of its length-based price."""


@dataclass(frozen=True)
class DistortionBound:
    """Per-shell bounds: ``area`` on the area distortion, ``angle`` on the angle distortion; flipped and
    zero-area UV faces always exceed it."""

    area: float
    angle: float

    @classmethod
    def of(cls, max_distortion: float | None, max_angle: float | None = None) -> "DistortionBound | None":
        """The bound of the unwrap options (None when ``max_distortion`` is None: no distortion cuts)."""
        if max_distortion is None:
            return None
        return cls(float(max_distortion), float(max_angle if max_angle is not None
                                                else ANGLE_PER_AREA * max_distortion))


def shell_excess(cut: CutMesh, uv: np.ndarray, bound: DistortionBound) -> tuple[np.ndarray, np.ndarray, dict]:
    """``(exceeds (S,) bool, excess (S,) float, per-face figures)`` of the map ``uv (Vc, 2)`` of ``cut``; the
    excess is the larger of area / area bound and angle / angle bound (plus 1 per flipped face): above 1 exceeds."""
    per_face = face_distortion((cut.vertices, cut.faces), uv[cut.faces], cut.shell_of_face)
    figs = shell_figures(per_face, cut.shell_of_face)
    excess = np.array([max(f["area_distortion"] / bound.area, f["angle_distortion"] / bound.angle) + f["flips"]
                       for f in figs], dtype=np.float64)
    return excess > 1.0, excess, per_face


def face_stretch(per_face: dict) -> np.ndarray:
    """``(F,)`` how far each face is from isometric: ``|ln r_f| + ln(s1 / s2)`` (0 = isometric; a flipped or
    zero-area face, with ``r_f`` floored, scores high)."""
    d = np.abs(np.log(per_face["r"])) + np.log(per_face["sigma1"] / per_face["sigma2"])
    d = np.where(per_face["flipped"], np.maximum(d, 30.0), d)
    return np.where(per_face["weight"] > 0, d, 0.0)


def distortion_paths(cut: CutMesh, per_face: dict, shells: np.ndarray, probabilities: np.ndarray | None = None,
                     paths: np.ndarray | None = None) -> np.ndarray:
    """Source edge ids of the cuts for the listed shells: the cheapest path (see the module) along the shell's
    uncut edges from its boundary to its interior vertex of highest stretch (area-weighted over its faces) times
    distance from the boundary; ``paths (len(shells),)`` such paths per shell (default 1), each next one measured
    from the boundary and the paths before it. A shell without interior vertices (a strip) gets its most stretched
    chord instead, which splits it in two. ``probabilities (E,)``, the model's seam probabilities over the
    source edges, make likely seams cheaper. Shells without a boundary or an uncut edge get nothing."""
    ct = cut.topology
    e = ct.edges
    n_v = len(cut.vertices)
    shells = np.asarray(shells, dtype=np.int64)
    paths = np.ones(len(shells), dtype=np.int64) if paths is None else np.asarray(paths, dtype=np.int64)
    pick = np.zeros(cut.n_shells, dtype=bool)
    pick[shells] = True
    d_f = face_stretch(per_face)
    w_f = per_face["weight"]
    corners = cut.faces.reshape(-1)
    num = np.bincount(corners, weights=np.repeat(w_f * d_f, 3), minlength=n_v)
    den = np.bincount(corners, weights=np.repeat(w_f, 3), minlength=n_v)
    v_score = np.where(den > 0, num / np.where(den > 0, den, 1.0), 0.0)
    in_pick = pick[cut.shell_of_vertex[e[:, 0]]]
    inner = np.flatnonzero(in_pick & (ct.edge_face_count == 2))
    sources = np.zeros(n_v, dtype=bool)
    sources[e[in_pick & ct.boundary].reshape(-1)] = True
    if not len(inner) or not sources.any():
        return np.zeros(0, dtype=np.int64)
    g, d_e = _price_graph(cut, inner, d_f, w_f, probabilities)
    on_b = sources.copy()
    keys = e[:, 0] * n_v + e[:, 1]
    path: list[int] = []
    reached = np.zeros(0, dtype=np.int64)
    for k in range(int(paths.max(initial=1))):
        dist, pred = dijkstra(g, indices=np.flatnonzero(sources), min_only=True, return_predecessors=True)[:2]
        target = _targets(cut, v_score, sources, dist, shells[paths > k])
        if not k:
            reached = cut.shell_of_vertex[target]
        for v in target.tolist():
            sources[v] = True
            while pred[v] >= 0:
                u = int(pred[v])
                path.append(min(u, v) * n_v + max(u, v))
                sources[u] = True
                v = u
    cut_edges = np.searchsorted(keys, np.asarray(path, dtype=np.int64))
    # A shell without an interior vertex (a strip) is split instead, across its most stretched chord.
    chords = _chords(cut, inner, d_e, on_b, np.setdiff1d(shells, reached))
    return unique(cut.edge_to_source[np.r_[cut_edges, chords]])


def _price_graph(cut: CutMesh, inner: np.ndarray, d_f: np.ndarray, w_f: np.ndarray,
                 probabilities: np.ndarray | None):
    """The cut-vertex graph over the ``inner`` cut edges priced as the module says, and each edge's stretch (the
    mean :func:`face_stretch` of its two faces)."""
    e = cut.topology.edges[inner]
    ef = cut.topology.edge_faces[inner]
    d_e = 0.5 * (d_f[ef[:, 0]] + d_f[ef[:, 1]])
    mean_d = np.bincount(cut.shell_of_face, weights=w_f * d_f, minlength=cut.n_shells) / np.maximum(
        np.bincount(cut.shell_of_face, weights=w_f, minlength=cut.n_shells), 1e-300)
    length = np.linalg.norm(cut.vertices[e[:, 1]] - cut.vertices[e[:, 0]], axis=1)
    price = length / (1.0 + d_e / np.maximum(mean_d[cut.shell_of_vertex[e[:, 0]]], 1e-12))
    if probabilities is not None:
        p = np.clip(np.asarray(probabilities, dtype=np.float64)[cut.edge_to_source[inner]], 0.0, 1.0)
        price = price * (1.0 - PROBABILITY_DISCOUNT * p)
    price = priced(cut, inner, np.maximum(price, 1e-12 * max(float(price.max()), 1e-300)))
    return edge_graph(len(cut.vertices), e, price), d_e


def _chords(cut: CutMesh, inner: np.ndarray, d_e: np.ndarray, on_b: np.ndarray, shells: np.ndarray) -> np.ndarray:
    """Per listed shell, its uncut edge with both ends on the boundary and the most stretched faces beside it
    (cut-mesh edge ids; shells without such an edge are left out)."""
    e = cut.topology.edges[inner]
    sv = cut.shell_of_vertex[e[:, 0]]
    ok = on_b[e[:, 0]] & on_b[e[:, 1]] & np.isin(sv, shells)
    cand = np.flatnonzero(ok)
    if not len(cand):
        return np.zeros(0, dtype=np.int64)
    polygon_edge = np.ones(len(cand), dtype=bool) if cut.diagonal is None else ~cut.diagonal[inner[cand]]
    cand = cand[np.lexsort((d_e[cand], polygon_edge, sv[cand]))]  # the last per shell: a polygon edge if any
    last = np.r_[sv[cand][1:] != sv[cand][:-1], True]
    return inner[cand[last]]


def _targets(cut: CutMesh, v_score: np.ndarray, on_b: np.ndarray, dist: np.ndarray, shells: np.ndarray) -> np.ndarray:
    """Per listed shell, its reachable interior vertex of highest ``v_score`` times its distance ``dist`` from the
    boundary (shells without one are left out)."""
    sv = cut.shell_of_vertex
    ok = ~on_b & np.isfinite(dist) & (dist > 0) & np.isin(sv, shells)
    cand = np.flatnonzero(ok)
    if not len(cand):
        return cand
    # Stretched and far from the boundary: a long cut into a stretched region relieves more than a short one.
    order = np.lexsort((v_score[cand] * dist[cand], sv[cand]))
    cand = cand[order]
    last = np.r_[sv[cand][1:] != sv[cand][:-1], True]
    return cand[last]


def split_in_two(cut: CutMesh, shell: int) -> np.ndarray:
    """Source edge ids that split one shell in two, by growing two charts (in the way of xatlas' chart growing):
    from the face whose normal deviates most from the shell's mean normal and the face whose normal deviates most
    from that one, each face joins the seed it reaches at the lower cost, where entering a face costs the shared
    edge's length times ``1 + SPLIT_NORMAL_WEIGHT * (1 - n . n_seed)``. The cut runs where the two charts meet,
    so along the shell's sharpest crease between them. Empty when the shell has fewer than two faces."""
    fids = np.flatnonzero(cut.shell_of_face == shell)
    if len(fids) < 2:
        return np.zeros(0, dtype=np.int64)
    ct = cut.topology
    p = cut.vertices[cut.faces[fids]]
    nrm = np.cross(p[:, 1] - p[:, 0], p[:, 2] - p[:, 0])
    area = np.linalg.norm(nrm, axis=1)
    nrm = nrm / np.maximum(area, 1e-300)[:, None]
    mean = (nrm * area[:, None]).sum(0)
    a = int(np.argmin(nrm @ mean))
    b = int(np.argmin(nrm @ nrm[a]))
    if a == b:
        centre = p.mean(1)
        a = int(np.argmax(np.linalg.norm(centre - centre.mean(0), axis=1)))
        b = int(np.argmax(np.linalg.norm(centre - centre[a], axis=1)))
    local = np.full(len(cut.faces), -1, dtype=np.int64)
    local[fids] = np.arange(len(fids))
    inner = np.flatnonzero((ct.edge_face_count == 2) & (cut.shell_of_vertex[ct.edges[:, 0]] == shell))
    f1, f2 = local[ct.edge_faces[inner, 0]], local[ct.edge_faces[inner, 1]]
    length = np.linalg.norm(cut.vertices[ct.edges[inner, 1]] - cut.vertices[ct.edges[inner, 0]], axis=1)
    dist = []
    for seed in (a, b):
        enter = 1.0 + SPLIT_NORMAL_WEIGHT * (1.0 - nrm @ nrm[seed])
        w = np.maximum(np.r_[length * enter[f2], length * enter[f1]], 1e-12)
        g = sp.coo_matrix((w, (np.r_[f1, f2], np.r_[f2, f1])), shape=(len(fids),) * 2).tocsr()
        dist.append(dijkstra(g, indices=seed))
    label = (dist[1] < dist[0]).astype(np.int64)
    label = _whole_polygons(cut, inner, f1, f2, label, dist[1] - dist[0], (a, b))
    label = _keep_seed_components(label, f1, f2, (a, b))
    return unique(cut.edge_to_source[inner[label[f1] != label[f2]]])


def _whole_polygons(cut: CutMesh, inner, f1, f2, label, margin, seeds: tuple) -> np.ndarray:
    """``label`` with every polygon (faces joined across a triangulation diagonal) on one side: the side its
    faces are nearer to on the whole (``margin`` = distance to seed b less distance to seed a, summed over
    the polygon: negative puts it with b, label 1). Unchanged when the seeds would share a
    polygon's side."""
    if cut.diagonal is None:
        return label
    on_diag = cut.diagonal[inner]
    n = len(label)
    g = sp.coo_matrix((np.ones(int(on_diag.sum())), (f1[on_diag], f2[on_diag])), shape=(n, n))
    _, poly = connected_components(g, directed=False)
    side = (np.bincount(poly, weights=np.where(np.isfinite(margin), margin, 0.0)) < 0).astype(np.int64)
    out = side[poly]
    out[poly == poly[seeds[0]]], out[poly == poly[seeds[1]]] = 0, 1
    return out if poly[seeds[0]] != poly[seeds[1]] else label


def _keep_seed_components(label: np.ndarray, f1: np.ndarray, f2: np.ndarray, seeds: tuple) -> np.ndarray:
    """Faces of one label cut off from that label's seed go to the other label (one pass each way), so each
    chart is one piece."""
    n = len(label)
    for k in (0, 1):
        same = (label[f1] == label[f2]) & (label[f1] == k)
        g = sp.coo_matrix((np.ones(int(same.sum())), (f1[same], f2[same])), shape=(n, n))
        _, comp = connected_components(g, directed=False)
        label = np.where((label == k) & (comp != comp[seeds[k]]), 1 - k, label)
    return label

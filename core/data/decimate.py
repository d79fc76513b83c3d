"""Seam-preserving decimation of a labelled mesh to a target face count.

Half-edge collapses (a vertex ``u`` merges into a neighbour ``v``, which stays where it is) ordered by quadric error
(Garland-Heckbert), with locks that keep the UV seams:

- a vertex on no seam or boundary may collapse into any neighbour;
- a vertex in the middle of a seam chain (exactly two seam edges, no boundary edge) may only slide along the chain,
  into one of its two seam neighbours; a boundary-chain vertex likewise along the boundary;
- seam junctions, seam endpoints, vertices where seams meet the boundary, and non-manifold vertices never move.

Every collapse keeps the surface manifold (link condition), does not fold a face in 3D or flip it in UV space, and
never joins a chain's ends (a seam loop keeps at least three edges). UVs are carried per *wedge* (the corners
around a vertex that are connected without crossing a seam), so every output seam edge spans a piece of an input
seam chain between two input seam vertices, no chain disappears and the shells are the same faces, coarser.
The output is a labelled triangle mesh. ``seed`` jitters the collapse order so that each call can give a
different tessellation. The collapse state and its checks are :mod:`core.data.collapse`.
"""

from __future__ import annotations

import heapq
from dataclasses import dataclass

import numpy as np
from scipy.sparse.csgraph import connected_components

from core.data.collapse import Collapser
from core.errors import GraphSeamError, MeshError
from core.mesh import Mesh, shell_labels
from core.progress import CancelToken, ProgressCallback, report


@dataclass(frozen=True)
class DecimateOptions:
    """Options of :func:`decimate`.

    Attributes:
        jitter: collapse costs are multiplied by ``1 + jitter * U(0, 1)`` (seeded), so seeds give different
            tessellations; 0 gives the plain quadric order.
        feature_weight: weight of the planes through seam and boundary edges added to the quadrics (keeps the
            shape of seam chains when their vertices slide).
        max_normal_turn: a collapse is refused when a surviving face's normal turns by more than this (radians).
    """

    jitter: float = 0.3
    feature_weight: float = 10.0
    max_normal_turn: float = 1.2


def decimate(mesh: Mesh, target_faces: int, seed: int = 0, options: DecimateOptions = DecimateOptions(),
             progress: ProgressCallback | None = None, cancel: CancelToken | None = None) -> Mesh:
    """Decimate a labelled triangle mesh to ``target_faces`` faces keeping its UV seams (module docstring).

    Returns a new :class:`Mesh` with ``corner_uvs``; ``metadata["source_vertex_ids"]`` maps its vertices to the
    input's (positions are the input's: half-edge collapses never move a vertex).

    Raises:
        MeshError: the mesh has no UV map (no seam labels to keep).
        GraphSeamError: ``target_faces`` above the input's face count, or below what the seams allow (the message
            says how far it got).
    """
    if not mesh.has_uvs:
        raise MeshError(mesh.name, "has no UV map, so there are no seams to preserve; decimate needs a labelled mesh")
    target_faces = int(target_faces)
    if target_faces > mesh.n_faces:
        raise GraphSeamError(f"{mesh.name}: target {target_faces} faces is above the input's {mesh.n_faces} "
                             "(decimation only removes faces)")
    if target_faces < 4:
        raise GraphSeamError(f"{mesh.name}: target {target_faces} faces is too small (at least 4)")
    seams = mesh.uv_seams
    state = Collapser(mesh, seams, options, np.random.default_rng(int(seed)))
    floor = state.face_floor(mesh)
    if target_faces < floor:
        raise GraphSeamError(f"{mesh.name}: target {target_faces} faces is below what the seams need (at least "
                             f"{floor} faces keep every seam junction, endpoint and loop)")
    state.push_all(mesh.edges, seams, mesh.topology.boundary)
    start = mesh.n_faces
    step = max(1, (start - target_faces) // 100)
    last = 0
    while state.n_alive > target_faces and state.heap:
        _, u, v, vu, vv = heapq.heappop(state.heap)
        if vu != state.version[u] or vv != state.version[v] or not state.vf[u]:
            continue
        if state.try_collapse(u, v):
            done = start - state.n_alive
            if done - last >= step:
                last = done
                report(progress, "decimate", done, start - target_faces)
                if cancel is not None:
                    cancel.raise_if_cancelled()
    if state.n_alive > target_faces:
        raise GraphSeamError(f"{mesh.name}: cannot reach {target_faces} faces while keeping every seam chain and "
                             f"shell; the seams need about {state.n_alive} faces (stopped there)")
    report(progress, "decimate", start - target_faces, start - target_faces)
    faces = np.array(state.flist, dtype=np.int64)[state.alive]
    wedges = np.array(state.wlist, dtype=np.int64)[state.alive]
    used, new_faces = np.unique(faces, return_inverse=True)
    return Mesh(vertices=mesh.vertices[used], faces=new_faces.reshape(-1, 3), corner_uvs=state.wedge_uv[wedges],
                name=mesh.name, metadata={"source_vertex_ids": used, "decimated_from": mesh.n_faces,
                                          "decimate_seed": int(seed)})


def seam_preservation_problems(original: Mesh, decimated: Mesh) -> list[str]:
    """What a decimated mesh broke of the original's seams (empty when nothing): every output seam edge must
    follow an input seam path through removed vertices only, junctions and endpoints must be kept with their
    degree, and the shell count must match. ``decimated.metadata["source_vertex_ids"]`` maps its vertices."""
    import scipy.sparse as sp

    problems = []
    src = np.asarray(decimated.metadata["source_vertex_ids"])
    in_seams = original.uv_seams
    out_seams = decimated.uv_seams
    n_in = original.n_vertices
    in_edges = original.edges[in_seams]
    deg_in = np.bincount(in_edges.reshape(-1), minlength=n_in)
    out_edges = src[decimated.edges[out_seams]]
    deg_out = np.zeros(n_in, dtype=np.int64)
    np.add.at(deg_out, out_edges.reshape(-1), 1)
    if (deg_in[out_edges.reshape(-1)] == 0).any():
        problems.append("an output seam edge ends at a vertex that is on no input seam")
    special = np.nonzero((deg_in > 0) & (deg_in != 2))[0]
    if not np.array_equal(deg_out[special], deg_in[special]):
        problems.append("a seam junction or endpoint lost or changed its seam degree")
    kept = np.zeros(n_in, dtype=bool)
    kept[src] = True
    # Input seam graph restricted to removed vertices: each output seam edge (a, b) must join a and b through it.
    removed_chain = in_edges[~kept[in_edges[:, 0]] & ~kept[in_edges[:, 1]]]
    graph = sp.coo_matrix((np.ones(len(removed_chain)), (removed_chain[:, 0], removed_chain[:, 1])),
                          shape=(n_in, n_in))
    _, comp = connected_components(graph, directed=False)
    in_pairs = {tuple(e) for e in in_edges.tolist()}
    via = {}
    for a, b in in_edges.tolist():
        for x, y in ((a, b), (b, a)):
            if kept[x] and not kept[y]:
                via.setdefault(x, set()).add(int(comp[y]))
    for a, b in out_edges.tolist():
        if (min(a, b), max(a, b)) in in_pairs:
            continue
        if not (via.get(a, set()) & via.get(b, set())):
            problems.append(f"output seam edge ({a}, {b}) does not follow an input seam chain")
            break
    n_in_shells = shell_labels(original, in_seams)[0]
    n_out_shells = shell_labels(decimated, out_seams)[0]
    if n_in_shells != n_out_shells:
        problems.append(f"shell count changed from {n_in_shells} to {n_out_shells}")
    return problems

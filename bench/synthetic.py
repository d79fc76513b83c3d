"""The geometry benchmarks' shared inputs: subdivided meshes whose artist seams carry over exactly, and seam
probabilities derived from known seams (thick, noisy and gappy, as a network's are), so every size and every mesh
has a known answer without a trained model.

Used by bench_unwrap, bench_nesting, bench_scaling and bench_seam_ends (and the GUI benchmark's mesh).
"""

from __future__ import annotations

from pathlib import Path

import numpy as np

from bench.common import MAKEHUMAN
from core.mesh import Mesh, vertex_graph

SPLITS = (2, 3, 3)
"""Edge splits per subdivision step of the female1605 proxy: 3168 -> 12,672 -> 114,048 -> 1,026,432 faces."""
FEMALE1605 = MAKEHUMAN / "proxymeshes" / "female1605.obj"
BASE_BODY = MAKEHUMAN / "base" / "base.obj"


def mh_body_10k() -> Mesh:
    """The MakeHuman base body decimated to 10000 faces with its seams kept (``core.data.decimate``): the
    "10k-face body" of the targets."""
    from core.data.decimate import decimate
    from core.io import load_mesh

    return decimate(load_mesh(BASE_BODY, group="body"), 10000, seed=0)


def midpoint_subdivide(mesh: Mesh) -> Mesh:
    """Split every triangle into four at its edge midpoints; corner UVs are split the same way, so the UV map
    (and its seams: every half of a seam edge is a seam) carries over exactly."""
    topo = mesh.topology
    v = mesh.vertices
    e = topo.edges
    nv = len(v)
    mid = nv + topo.face_edges  # (F,3): midpoint of edge k = F[f,k] -> F[f,k+1]
    a, b, c = mesh.faces[:, 0], mesh.faces[:, 1], mesh.faces[:, 2]
    mab, mbc, mca = mid[:, 0], mid[:, 1], mid[:, 2]
    faces = np.concatenate([np.stack([a, mab, mca], 1), np.stack([mab, b, mbc], 1),
                            np.stack([mca, mbc, c], 1), np.stack([mab, mbc, mca], 1)])
    verts = np.r_[v, 0.5 * (v[e[:, 0]] + v[e[:, 1]])]
    uv = None
    if mesh.corner_uvs is not None:
        t = mesh.corner_uvs
        ua, ub, uc = t[:, 0], t[:, 1], t[:, 2]
        uab, ubc, uca = 0.5 * (ua + ub), 0.5 * (ub + uc), 0.5 * (uc + ua)
        uv = np.concatenate([np.stack([ua, uab, uca], 1), np.stack([uab, ub, ubc], 1),
                             np.stack([uca, ubc, uc], 1), np.stack([uab, ubc, uca], 1)])
    return Mesh(verts, faces, corner_uvs=uv, name=f"{Path(mesh.name).stem}-sub{len(faces)}")


def subdivide(mesh: Mesh, n: int) -> Mesh:
    """Split every edge into ``n`` equal parts and every triangle into ``n * n`` (``n = 2``: midpoint
    subdivision); corner UVs are interpolated linearly, so the UV map and its seams carry over exactly."""
    topo = mesh.topology
    v, e, f, fe = mesh.vertices, topo.edges, mesh.faces, topo.face_edges
    nv, ne, nf = len(v), len(e), mesh.n_faces
    # Lattice points (i, j), i + j <= n, of each face: barycentric weights (n-i-j, i, j) / n on its corners.
    lattice = [(i, j) for i in range(n + 1) for j in range(n + 1 - i)]
    index = {p: k for k, p in enumerate(lattice)}
    bary = np.array([[n - i - j, i, j] for i, j in lattice], dtype=np.float64) / n
    inner = [k for k, (i, j) in enumerate(lattice) if i > 0 and j > 0 and i + j < n]
    gid = np.empty((nf, len(lattice)), dtype=np.int64)

    def on_edge(k: int, t: int) -> np.ndarray:
        # The point t/n of the way along face edge k (corner k -> k+1): edge points are shared by both faces.
        ids = fe[:, k]
        s = np.where(e[ids, 0] == f[:, k], t, n - t)
        return nv + ids * (n - 1) + s - 1

    for k, (i, j) in enumerate(lattice):
        w = n - i - j
        if max(i, j, w) == n:
            gid[:, k] = f[:, 0 if w == n else 1 if i == n else 2]
        elif j == 0:
            gid[:, k] = on_edge(0, i)
        elif w == 0:
            gid[:, k] = on_edge(1, j)
        elif i == 0:
            gid[:, k] = on_edge(2, w)
    gid[:, inner] = nv + ne * (n - 1) + np.arange(nf)[:, None] * len(inner) + np.arange(len(inner))
    tris = []
    for i in range(n):
        for j in range(n - i):
            tris.append((index[(i, j)], index[(i + 1, j)], index[(i, j + 1)]))
            if i + j < n - 1:
                tris.append((index[(i + 1, j)], index[(i + 1, j + 1)], index[(i, j + 1)]))
    tris = np.array(tris)
    t = (np.arange(1, n) / n)[None, :, None]
    verts = np.r_[v, (v[e[:, 0], None] * (1 - t) + v[e[:, 1], None] * t).reshape(-1, 3),
                  np.einsum("pk,fkd->fpd", bary[inner], v[f]).reshape(-1, 3)]
    uv = None
    if mesh.corner_uvs is not None:
        uv = np.einsum("pk,fkd->fpd", bary, mesh.corner_uvs)[:, tris].reshape(-1, 3, 2)
    return Mesh(verts, gid[:, tris].reshape(-1, 3), corner_uvs=uv, name=f"{Path(mesh.name).stem}-sub{nf * n * n}")


def noisy_probabilities(mesh: Mesh, seams: np.ndarray, seed: int = 0, noise: float = 0.25,
                        gaps: int = 6) -> np.ndarray:
    """Seam probabilities derived from known seams: high on them, fading over two rings of neighbours, uniform
    noise, and ``gaps`` patches where the probability is scaled by 0.3, so the raw prediction is both thick and
    incomplete, as a network's is."""
    from scipy.sparse.csgraph import dijkstra

    from core.seams.skeleton import seam_eligible

    rng = np.random.default_rng(seed)
    g = vertex_graph(mesh)
    sv = np.unique(mesh.edges[seams])
    d = dijkstra(g, indices=sv, min_only=True, unweighted=True)
    de = np.maximum(d[mesh.edges[:, 0]], d[mesh.edges[:, 1]])
    p = 0.85 * np.exp(-de ** 2 / 1.5) + noise * rng.random(mesh.n_edges)
    p[seams] = np.maximum(p[seams], 0.7)
    if gaps and len(sv):
        centres = rng.choice(sv, size=min(gaps, len(sv)), replace=False)
        dg = dijkstra(g, indices=centres, min_only=True, unweighted=True)
        near = np.minimum(dg[mesh.edges[:, 0]], dg[mesh.edges[:, 1]]) <= 1
        p[near] *= 0.3
    return np.clip(p, 0, 1) * seam_eligible(mesh)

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
different tessellation.
"""

from __future__ import annotations

import heapq
from math import sqrt
from dataclasses import dataclass

import numpy as np
from scipy.sparse import coo_matrix
from scipy.sparse.csgraph import connected_components

from core.errors import GraphSeamError, MeshError
from core.mesh import UV_TOLERANCE, Mesh, shell_labels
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


def corner_wedges(mesh: Mesh, seams: np.ndarray) -> np.ndarray:
    """``(F, 3)`` wedge id of every face corner: corners of one vertex joined across non-seam interior edges."""
    topo = mesh.topology
    keep = topo.interior & ~seams
    ef = topo.edge_faces[keep]
    e = topo.edges[keep]
    rows, cols = [], []
    for end in (0, 1):
        vertex = e[:, end]
        for_faces = []
        for side in (0, 1):
            f = ef[:, side]
            k = np.argmax(mesh.faces[f] == vertex[:, None], axis=1)
            for_faces.append(3 * f + k)
        rows.append(for_faces[0])
        cols.append(for_faces[1])
    rows, cols = np.concatenate(rows), np.concatenate(cols)
    n = 3 * mesh.n_faces
    graph = coo_matrix((np.ones(len(rows), np.int8), (rows, cols)), shape=(n, n))
    _, labels = connected_components(graph, directed=False)
    return labels.reshape(-1, 3).astype(np.int64)


def _plane_quadrics(vertices: np.ndarray, faces: np.ndarray, seams_and_boundary: np.ndarray,
                    edges: np.ndarray, edge_faces: np.ndarray, weight: float) -> np.ndarray:
    """``(V, 4, 4)`` area-weighted face-plane quadrics plus perpendicular planes along feature edges."""
    p = vertices[faces]
    n = np.cross(p[:, 1] - p[:, 0], p[:, 2] - p[:, 0])
    area2 = np.linalg.norm(n, axis=1)
    unit = n / np.maximum(area2, 1e-300)[:, None]
    plane = np.concatenate([unit, -np.einsum("ij,ij->i", unit, p[:, 0])[:, None]], axis=1)
    kf = np.einsum("fi,fj->fij", plane, plane) * (area2 / 2)[:, None, None]
    q = np.zeros((len(vertices), 4, 4))
    for c in range(3):
        np.add.at(q, faces[:, c], kf)
    fe = np.nonzero(seams_and_boundary)[0]
    if len(fe):
        a, b = vertices[edges[fe, 0]], vertices[edges[fe, 1]]
        d = b - a
        length = np.linalg.norm(d, axis=1)
        side_normal = np.cross(d, unit[edge_faces[fe, 0]])
        side_normal /= np.maximum(np.linalg.norm(side_normal, axis=1), 1e-300)[:, None]
        sp = np.concatenate([side_normal, -np.einsum("ij,ij->i", side_normal, a)[:, None]], axis=1)
        ke = np.einsum("fi,fj->fij", sp, sp) * (weight * length ** 2)[:, None, None]
        np.add.at(q, edges[fe, 0], ke)
        np.add.at(q, edges[fe, 1], ke)
    return q


class _Collapser:
    """Mutable mesh state for the collapse loop (plain Python containers: the loop is sequential)."""

    def __init__(self, mesh: Mesh, seams: np.ndarray, options: DecimateOptions, rng: np.random.Generator):
        topo = mesh.topology
        self.options = options
        self.rng = rng
        self.pos = mesh.vertices
        self.faces = mesh.faces.copy()
        wedges = corner_wedges(mesh, seams)
        self.wedge = wedges.copy()
        n_w = int(wedges.max()) + 1
        uv_sum = np.zeros((n_w, 2))
        np.add.at(uv_sum, wedges.reshape(-1), mesh.corner_uvs.reshape(-1, 2))
        self.wedge_uv = uv_sum / np.bincount(wedges.reshape(-1), minlength=n_w)[:, None]
        self.alive = np.ones(mesh.n_faces, dtype=bool)
        self.n_alive = mesh.n_faces
        n_v = mesh.n_vertices
        self.vf: list[set[int]] = [set() for _ in range(n_v)]
        for f, tri in enumerate(self.faces.tolist()):
            for v in tri:
                self.vf[v].add(f)
        self.seam_nb: list[set[int]] = [set() for _ in range(n_v)]
        self.bnd_nb: list[set[int]] = [set() for _ in range(n_v)]
        for a, b in topo.edges[seams].tolist():
            self.seam_nb[a].add(b)
            self.seam_nb[b].add(a)
        for a, b in topo.edges[topo.boundary].tolist():
            self.bnd_nb[a].add(b)
            self.bnd_nb[b].add(a)
        locked = np.zeros(n_v, dtype=bool)
        locked[topo.edges[topo.nonmanifold].reshape(-1)] = True
        seam_deg = np.array([len(s) for s in self.seam_nb])
        bnd_deg = np.array([len(s) for s in self.bnd_nb])
        locked |= (seam_deg > 0) & (bnd_deg > 0)
        locked |= (seam_deg > 0) & (seam_deg != 2)
        locked |= (bnd_deg > 0) & (bnd_deg != 2)
        # A vertex whose corners form more wedges than its seams explain has a non-disc fan: leave it alone.
        pairs = np.unique(np.column_stack([self.faces.reshape(-1), wedges.reshape(-1)]), axis=0)
        n_wedges = np.bincount(pairs[:, 0], minlength=n_v)
        expected = np.where(seam_deg > 0, seam_deg, 1)
        locked |= n_wedges != expected
        self.locked = locked
        # A vertex is "split" when it has several wedges with pairwise different UVs: an edge whose two sides
        # differ there is a seam by value. Sliding a chain needs the new edge to differ at one of its ends.
        self.split = np.zeros(n_v, dtype=bool)
        starts = np.searchsorted(pairs[:, 0], np.arange(n_v))
        for v in np.nonzero(n_wedges >= 2)[0].tolist():
            uvs = self.wedge_uv[pairs[starts[v]:starts[v] + n_wedges[v], 1]]
            d = np.abs(uvs[:, None, :] - uvs[None, :, :]).max(axis=2)
            np.fill_diagonal(d, np.inf)
            self.split[v] = bool((d > UV_TOLERANCE).all())
        self.quadric = _plane_quadrics(self.pos, self.faces, seams | topo.boundary, topo.edges, topo.edge_faces,
                                       options.feature_weight)
        # The collapse loop works on plain lists (much faster than numpy for one fan at a time).
        self.flist = self.faces.tolist()
        self.wlist = self.wedge.tolist()
        self.plist = [tuple(p) for p in self.pos.tolist()]
        self.uvlist = [tuple(t) for t in self.wedge_uv.tolist()]
        self.split = self.split.tolist()
        self.locked_list = self.locked.tolist()
        self.version = np.zeros(n_v, dtype=np.int64)
        self.heap: list = []
        self.min_cos = float(np.cos(options.max_normal_turn))

    def face_floor(self, mesh: Mesh) -> int:
        """A lower bound on the faces any seam-keeping decimation can reach: locked vertices never go, a seam or
        boundary loop without locked vertices keeps three, and ``F = 2V - 2*chi - B`` (``B`` cannot grow)."""
        topo = mesh.topology
        feature = topo.edges[mesh.uv_seams | topo.boundary]
        n_v = mesh.n_vertices
        graph = coo_matrix((np.ones(len(feature)), (feature[:, 0], feature[:, 1])), shape=(n_v, n_v))
        _, comp = connected_components(graph, directed=False)
        on_feature = np.zeros(n_v, dtype=bool)
        on_feature[feature.reshape(-1)] = True
        comps = np.unique(comp[on_feature])
        with_lock = np.unique(comp[on_feature & self.locked])
        free_loops = len(np.setdiff1d(comps, with_lock))
        v_min = int(self.locked.sum()) + 3 * free_loops
        chi = n_v - mesh.n_edges + mesh.n_faces
        return max(1, 2 * v_min - 2 * chi - int(topo.boundary.sum()))

    # -- candidates ---------------------------------------------------------------------------------------------
    def movable_along(self, u: int, v: int) -> bool:
        if self.locked_list[u]:
            return False
        if self.seam_nb[u]:
            return v in self.seam_nb[u]
        if self.bnd_nb[u]:
            return v in self.bnd_nb[u]
        return True

    def push_many(self, us, vs) -> None:
        """Queue the half-edge collapses ``us[i] -> vs[i]`` that the locks allow, with their costs."""
        pairs = [(u, v) for u, v in zip(us, vs) if self.movable_along(u, v)]
        if not pairs:
            return
        u, v = np.array(pairs, dtype=np.int64).T
        p = np.concatenate([self.pos[v], np.ones((len(v), 1))], axis=1)
        cost = np.einsum("ni,nij,nj->n", p, self.quadric[u] + self.quadric[v], p)
        jitter = self.rng.random((2, len(u)))
        cost = np.maximum(cost, 0.0) * (1.0 + self.options.jitter * jitter[0]) + 1e-18 * jitter[1]
        ver = self.version
        for c, a, b in zip(cost.tolist(), u.tolist(), v.tolist()):
            heapq.heappush(self.heap, (c, a, b, int(ver[a]), int(ver[b])))

    def push_all(self, edges: np.ndarray, seams: np.ndarray, boundary: np.ndarray) -> None:
        """Queue every allowed half-edge collapse of the input (vectorized :meth:`push_many`)."""
        has_seam = np.array([bool(s) for s in self.seam_nb])
        has_bnd = np.array([bool(s) for s in self.bnd_nb])
        u = np.concatenate([edges[:, 0], edges[:, 1]])
        v = np.concatenate([edges[:, 1], edges[:, 0]])
        seam2, bnd2 = np.r_[seams, seams], np.r_[boundary, boundary]
        ok = ~self.locked[u] & np.where(has_seam[u], seam2, np.where(has_bnd[u], bnd2, True))
        u, v = u[ok], v[ok]
        p = np.concatenate([self.pos[v], np.ones((len(v), 1))], axis=1)
        cost = np.einsum("ni,nij,nj->n", p, self.quadric[u] + self.quadric[v], p)
        jitter = self.rng.random((2, len(u)))
        cost = np.maximum(cost, 0.0) * (1.0 + self.options.jitter * jitter[0]) + 1e-18 * jitter[1]
        zeros = [0] * len(u)
        self.heap = list(zip(cost.tolist(), u.tolist(), v.tolist(), zeros, zeros))
        heapq.heapify(self.heap)

    def neighbours(self, u: int) -> set[int]:
        out = set()
        faces = self.flist
        for f in self.vf[u]:
            out.update(faces[f])
        out.discard(u)
        return out

    # -- one collapse -------------------------------------------------------------------------------------------
    def try_collapse(self, u: int, v: int) -> bool:
        faces, wedge, vf = self.flist, self.wlist, self.vf
        shared = vf[u] & vf[v]
        if len(shared) not in (1, 2):
            return False
        nu, nv = self.neighbours(u), self.neighbours(v)
        opposite = {x for f in shared for x in faces[f]} - {u, v}
        if (nu & nv) != opposite:
            return False
        chain = self.seam_nb[u] or self.bnd_nb[u]
        w_end = None
        if chain:
            (w_end,) = chain - {v}
            if w_end in nv:
                return False
            if self.seam_nb[u] and not (self.split[v] or self.split[w_end]):
                return False
        survivors = list(vf[u] - shared)
        if not survivors:
            return False
        remap = {}
        for g in shared:
            tri = faces[g]
            remap[wedge[g][tri.index(u)]] = wedge[g][tri.index(v)]
        pos, uv = self.plist, self.uvlist
        pv = pos[v]
        min_cos = self.min_cos
        updates = []
        l_min_new, l_max_old = float("inf"), 1e-300
        for f in survivors:
            tri = faces[f]
            k = tri.index(u)
            w_new = remap.get(wedge[f][k])
            if w_new is None:
                return False
            a, b, c = pos[tri[0]], pos[tri[1]], pos[tri[2]]
            n_old = _cross3(a, b, c)
            p = [a, b, c]
            p[k] = pv
            n_new = _cross3(*p)
            l_old = sqrt(n_old[0] ** 2 + n_old[1] ** 2 + n_old[2] ** 2)
            l_new = sqrt(n_new[0] ** 2 + n_new[1] ** 2 + n_new[2] ** 2)
            l_min_new = min(l_min_new, l_new)
            l_max_old = max(l_max_old, l_old)
            if n_old[0] * n_new[0] + n_old[1] * n_new[1] + n_old[2] * n_new[2] < min_cos * l_old * l_new:
                return False
            ws = wedge[f]
            t = [uv[ws[0]], uv[ws[1]], uv[ws[2]]]
            a_old = _area2(*t)
            t[k] = uv[w_new]
            a_new = _area2(*t)
            if (a_old > 0) != (a_new > 0) or (a_old < 0) != (a_new < 0) or abs(a_new) <= 1e-14:
                return False
            updates.append((f, k, w_new))
        if l_min_new <= 1e-12 * l_max_old:
            return False
        # Apply.
        for g in shared:
            self.alive[g] = False
            for x in faces[g]:
                vf[x].discard(g)
        self.n_alive -= len(shared)
        for f, k, w_new in updates:
            faces[f][k] = v
            wedge[f][k] = w_new
        vf[v].update(survivors)
        vf[u] = set()
        for nb in (self.seam_nb, self.bnd_nb):
            if v in nb[u]:
                nb[v].discard(u)
                nb[w_end].discard(u)
                nb[v].add(w_end)
                nb[w_end].add(v)
                nb[u] = set()
        self.quadric[v] += self.quadric[u]
        self.version[u] += 1
        self.version[v] += 1
        around = list(self.neighbours(v))
        self.push_many(around + [v] * len(around), [v] * len(around) + around)
        return True


def _cross3(a, b, c):
    """Normal (unnormalized) of triangle ``a, b, c`` (3-tuples)."""
    x1, y1, z1 = b[0] - a[0], b[1] - a[1], b[2] - a[2]
    x2, y2, z2 = c[0] - a[0], c[1] - a[1], c[2] - a[2]
    return (y1 * z2 - z1 * y2, z1 * x2 - x1 * z2, x1 * y2 - y1 * x2)


def _area2(a, b, c):
    """Twice the signed area of the UV triangle ``a, b, c``."""
    return (b[0] - a[0]) * (c[1] - a[1]) - (b[1] - a[1]) * (c[0] - a[0])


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
    state = _Collapser(mesh, seams, options, np.random.default_rng(int(seed)))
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

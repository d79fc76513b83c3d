"""The half-edge collapse loop behind :func:`core.data.decimate.decimate`: quadrics, seam locks, wedges.

:class:`Collapser` holds the mutable state of one decimation (faces, per-corner wedges and their UVs, vertex-face
sets, seam and boundary neighbours, quadrics, the candidate heap) and performs one checked collapse at a time;
:func:`corner_wedges` groups the face corners of each vertex that no seam separates, which is how UVs travel
with the collapses. The rules the locks and checks enforce are in :mod:`core.data.decimate`.
"""

from __future__ import annotations

import heapq
from math import sqrt
from typing import TYPE_CHECKING

import numpy as np
from scipy.sparse import coo_matrix
from scipy.sparse.csgraph import connected_components

from core import geometry
from core.mesh import UV_TOLERANCE, Mesh

if TYPE_CHECKING:  # the options class lives with decimate(), which imports this module
    from core.data.decimate import DecimateOptions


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
    n = geometry.face_normals(vertices, faces)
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


class Collapser:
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

"""Skeleton and small-shell merge that are nested in the threshold: raising the threshold never adds a seam.

The paper's skeleton (``core.seams.skeleton``) thins each threshold's candidate set on its own, so a higher threshold
can keep a side of a band that a lower threshold thinned away, and the small-shell merge can keep a boundary that
a lower threshold merged. This module builds the seams of *every* threshold at once, as a filtration: candidate
edges arrive one at a time from the highest probability down (ties by edge id), and a seam, once added, is never
taken away. The seams at threshold ``t`` are the state after the last edge with ``p >= t`` arrived, so
``seams(t2) ⊆ seams(t1)`` whenever ``t1 <= t2``, by construction.

State, on the candidate complex ``K`` seen so far (candidate edges, and the polygons all of whose edges are in
``K``): every vertex of ``K`` is either *kept* (a seam vertex, or the single *anchor* of a component that has no
seams yet) or *absorbed*, with a distance label (an upper bound on its distance in ``K`` edges to a kept vertex)
and a parent one edge closer. When an edge ``e = (u, w)`` arrives:

1. both ends new: a new component; the lower vertex id is its anchor, the other is absorbed at distance 1;
2. one end new: it is absorbed one edge beyond the other end; when that is more than the skeleton distance, the
   path from it to the kept set (through the parents) becomes seams;
3. ends in different components: if both have seams, ``e`` and the paths from its ends to the kept sets become
   seams (the skeleton keeps components connected); otherwise the seamless one (the smaller, when both are) gives
   up its anchor and is re-labelled from ``e``, and any vertex left farther than the skeleton distance gets its
   path to the kept set as seams;
4. ends in the same component: if ``e`` completes a polygon, the new loop is filled at once and nothing changes
   (the labels of its ends may shorten); otherwise ``e`` closes a real loop in ``K``, and ``e`` plus the paths
   from its ends to the kept set become seams.

So the seams stay one edge thick (a seam edge never completes a polygon whose other edges are seams), every
candidate vertex stays within the skeleton distance of a kept vertex, components stay connected and loops of
``K`` that were open when they formed are kept, as in the paper's thinning. The difference: which side of a band
survives is decided when the band forms (the higher-probability side arrives first and stays), not by re-thinning
from the lowest probability at each threshold.

Small shells: with ``min_shell_faces > 1``, a group of new seams that would cut off a shell of fewer faces is not
added (the shell stays part of its neighbour). This is the small-shell merge of the paper done as the seams
arrive, which keeps it nested too; a closed loop of seams is tested with a face search bounded by
``min_shell_faces`` per side, and only when the new seams close a cycle with existing seams or the mesh boundary.
A refused group leaves a gap: where it was a path to the kept set (rules 2 and 3), its far vertex becomes kept
without seams, so distances are measured from it and the seams go on beyond the gap. So with the size rule, the
distance and connectivity properties above hold except at these gaps.
"""

from __future__ import annotations

import heapq

import numpy as np

from core.mesh import Mesh, check_edge_array
from core.seams.skeleton import polygon_topology


def cuts_off_small_shell(face_edges: np.ndarray, edge_faces: np.ndarray, interior: np.ndarray, seams: np.ndarray,
                         e: int, limit: int) -> bool:
    """With ``seams`` (``(E,)`` bool, ``e`` among them), is one side of edge ``e`` a shell of fewer than ``limit``
    faces that does not reach the other side? A face search across interior non-seam edges, at most ``limit``
    faces per side, so its cost does not grow with the mesh."""
    f1, f2 = (int(f) for f in edge_faces[e])
    if f1 < 0 or f2 < 0:
        return False
    for start, goal in ((f1, f2), (f2, f1)):
        seen = {start}
        stack = [start]
        while stack and len(seen) < limit:
            f = stack.pop()
            for k in face_edges[f].tolist():
                if seams[k] or not interior[k]:
                    continue
                a, b = edge_faces[k].tolist()
                g = b if a == f else a
                if g == goal:
                    return False
                if g not in seen:
                    seen.add(g)
                    stack.append(g)
        if not stack and len(seen) < limit:
            return True
    return False


class _UnionFind:
    """Union-find over vertex ids (a dict, so only touched vertices cost anything); ``base(v)`` gives the
    initial parent (``v`` itself, or a shared super node)."""

    def __init__(self, base=None):
        self.parent: dict[int, int] = {}
        self.base = base

    def find(self, x: int) -> int:
        parent = self.parent
        root = parent.get(x)
        if root is None:
            root = x if self.base is None else self.base(x)
            if root == x:
                return x
            parent[x] = root
        path = []
        while True:
            nxt = parent.get(root)
            if nxt is None:
                nxt = root if self.base is None else self.base(root)
                if nxt == root:
                    break
                parent[root] = nxt
            path.append(root)
            root = nxt
        for y in path:
            parent[y] = root
        parent[x] = root
        return root


class _Filtration:
    """The arriving-edge state of :func:`nested_seams` (one threshold sweep)."""

    def __init__(self, mesh: Mesh, distance: int, min_shell_faces: int):
        self.distance = int(distance)
        self.min_faces = int(min_shell_faces)
        topo = mesh.topology
        pt = polygon_topology(mesh)
        self.edges = mesh.edges
        self.edge_faces = topo.edge_faces
        self.face_edges = topo.face_edges
        self.interior = topo.interior
        self.edge_polygons = pt.edge_polygons
        self.polygon_size = np.diff(pt.edge_ptr)
        on_border = np.zeros(mesh.n_vertices, dtype=bool)
        on_border[mesh.edges[~topo.interior].reshape(-1)] = True
        self.seams = np.zeros(mesh.n_edges, dtype=bool)
        self.label: dict[int, int] = {}          # 0 for kept vertices
        self.parent: dict[int, tuple[int, int]] = {}  # absorbed vertex -> (parent vertex, edge to it)
        self.adj: dict[int, list[int]] = {}
        self.comp = _UnionFind()
        self.comp_size: dict[int, int] = {}
        self.comp_anchor: dict[int, int] = {}     # seamless component root -> its anchor vertex
        # Seams plus the mesh border as one graph: a new seam joining two of its vertices closes a cycle.
        self.cut = _UnionFind(base=lambda v: -1 if v >= 0 and on_border[v] else v)
        self.filled: dict[int, int] = {}
        self.on_seam: set[int] = set()
        self.blocked: set[int] = set()  # kept without seams: their path to the kept set was refused
        self.sure = False  # the arriving edge is probable enough to close a small shell (keep_small_above)

    # -- paths and seams --------------------------------------------------------------------------------
    def path_to_kept(self, v: int) -> list[int]:
        """Edge ids from ``v`` along its parents to the first kept vertex."""
        out = []
        parent = self.parent
        while v in parent:
            v, e = parent[v]
            out.append(e)
        return out

    def add_seams(self, batch: list[int]) -> bool:
        """Make ``batch`` (edge ids) seams unless that cuts off a shell smaller than ``min_faces``; its vertices
        become kept. Returns whether the seams were added."""
        batch = [e for e in dict.fromkeys(batch) if not self.seams[e]]
        if not batch:
            return True
        edges = self.edges
        if self.min_faces > 1 and not self.sure:
            overlay: dict[int, int] = {}

            def root(x):
                r = self.cut.find(x)
                while r in overlay:
                    r = overlay[r]
                return r

            closing = []
            for e in batch:
                ra, rb = root(int(edges[e, 0])), root(int(edges[e, 1]))
                if ra == rb:
                    closing.append(e)
                else:
                    overlay[ra] = rb
            if closing:
                self.seams[batch] = True
                if any(self.cuts_off_small_shell(e) for e in closing):
                    self.seams[batch] = False
                    return False
        self.seams[batch] = True
        for e in batch:
            a, b = int(edges[e, 0]), int(edges[e, 1])
            ra, rb = self.cut.find(a), self.cut.find(b)
            if ra != rb:
                self.cut.parent[ra] = rb
            for v in (a, b):
                self.label[v] = 0
                self.parent.pop(v, None)
                self.on_seam.add(v)
                self.blocked.discard(v)
        self.comp_anchor.pop(self.comp.find(int(edges[batch[0], 0])), None)
        return True

    def cuts_off_small_shell(self, e: int) -> bool:
        """With the current seams, is one side of edge ``e`` a shell of fewer than ``min_faces`` faces?"""
        return cuts_off_small_shell(self.face_edges, self.edge_faces, self.interior, self.seams, e, self.min_faces)

    # -- labels -----------------------------------------------------------------------------------------
    def relabel(self, members: set[int], sources: list[tuple[int, int, int, int]]):
        """Shortest labels over ``members`` from ``sources`` ``(label, vertex, parent, edge)`` (Dijkstra with unit
        steps over the candidate edges seen so far); kept members are sources at 0."""
        heap = list(sources)
        heapq.heapify(heap)
        done = set()
        while heap:
            d, v, par, e = heapq.heappop(heap)
            if v in done:
                continue
            done.add(v)
            if par < 0:
                self.label[v] = 0
                self.parent.pop(v, None)
            else:
                self.label[v] = d
                self.parent[v] = (par, e)
            for k in self.adj[v]:
                x = self.other_end(k, v)
                if x in members and x not in done:
                    heapq.heappush(heap, (d + 1, x, v, k))

    def absorb_component(self, members: set[int], u: int, w: int, e: int):
        """The seamless component ``members`` (holding ``u``) gives up its anchor and is labelled from edge ``e``
        to ``w``; vertices left beyond the skeleton distance get their paths to the kept set as seams."""
        for _ in range(len(members) + 1):
            sources = [(0, v, -1, -1) for v in members if v in self.on_seam or v in self.blocked]
            if u not in self.on_seam:
                sources.append((self.label[w] + 1, u, w, e))
            self.relabel(members, sources)
            far = max(members, key=lambda v: (self.label[v], -v))
            if self.label[far] <= self.distance:
                return
            self.restore(far)

    def restore(self, v: int) -> bool:
        """Make the path from ``v`` to the kept set seams. When the small-shell rule refuses it, ``v`` becomes a
        kept vertex without seams instead (*blocked*): the refused path stays a gap, and later vertices measure
        their distance from ``v``, so the seams go on beyond the gap."""
        if self.add_seams(self.path_to_kept(v)):
            return True
        self.label[v] = 0
        self.parent.pop(v, None)
        self.blocked.add(v)
        return False

    def other_end(self, k: int, v: int) -> int:
        """The endpoint of edge ``k`` that is not ``v``."""
        a, b = int(self.edges[k, 0]), int(self.edges[k, 1])
        return a if b == v else b

    def members(self, v: int, skip: int) -> set[int]:
        """The vertices of ``v``'s component: a search over the candidate edges seen so far, except ``skip``."""
        out = {v}
        stack = [v]
        while stack:
            x = stack.pop()
            for k in self.adj[x]:
                if k == skip:
                    continue
                y = self.other_end(k, x)
                if y not in out:
                    out.add(y)
                    stack.append(y)
        return out

    # -- one arriving edge ------------------------------------------------------------------------------
    def arrive(self, e: int):
        a, b = int(self.edges[e, 0]), int(self.edges[e, 1])
        completes = False
        for p in self.edge_polygons[e].tolist():
            if p >= 0:
                c = self.filled.get(p, 0) + 1
                self.filled[p] = c
                completes |= c == self.polygon_size[p]
        new_a, new_b = a not in self.label, b not in self.label
        label, parent, comp = self.label, self.parent, self.comp
        if new_a and new_b:
            anchor, other = min(a, b), max(a, b)
            label[anchor], label[other] = 0, 1
            parent[other] = (anchor, e)
            self.adj[a], self.adj[b] = [e], [e]
            self.comp.parent[other] = anchor
            self.comp_size[anchor] = 2
            self.comp_anchor[anchor] = anchor
            if self.distance < 1:
                self.add_seams([e])
            return
        if new_a or new_b:
            w, u = (a, b) if new_a else (b, a)
            label[w] = label[u] + 1
            parent[w] = (u, e)
            self.adj[w] = [e]
            self.adj[u].append(e)
            r = comp.find(u)
            comp.parent[w] = r
            self.comp_size[r] += 1
            if label[w] > self.distance:
                self.restore(w)
            return
        self.adj[a].append(e)
        self.adj[b].append(e)
        ra, rb = comp.find(a), comp.find(b)
        if ra != rb:
            seamless_a, seamless_b = ra in self.comp_anchor, rb in self.comp_anchor
            if not seamless_a and not seamless_b:
                self._join(rb, ra)
                self.add_seams(self.path_to_kept(a) + [e] + self.path_to_kept(b))
            elif seamless_a and (not seamless_b or self.comp_size[ra] <= self.comp_size[rb]):
                members = self.members(a, e)
                self._join(rb, ra)
                self.absorb_component(members, a, b, e)
            else:
                members = self.members(b, e)
                self._join(ra, rb)
                self.absorb_component(members, b, a, e)
            return
        if completes:
            for u, w in ((a, b), (b, a)):
                if w in parent and label[u] + 1 < label[w]:
                    label[w] = label[u] + 1
                    parent[w] = (u, e)
            return
        self.add_seams([e] + self.path_to_kept(a) + self.path_to_kept(b))

    def _join(self, keep: int, other: int):
        """Union of component ``other`` into ``keep``; ``other``'s anchor, if any, is given up."""
        self.comp.parent[other] = keep
        self.comp_size[keep] += self.comp_size.pop(other)
        self.comp_anchor.pop(other, None)

def nested_seams(mesh: Mesh, probabilities: np.ndarray, candidates: np.ndarray, distance: int = 3,
                 min_shell_faces: int = 0, keep_small_above: float = 1.01) -> np.ndarray:
    """Seams ``(E,)`` bool from ``candidates`` ``(E,)`` bool (the edges at or above the threshold), nested in the
    threshold (see the module doc). ``probabilities`` ``(E,)`` give the arrival order (highest first, ties by
    edge id). An arriving edge of probability at least ``keep_small_above`` is never refused for the small-shell
    rule (every seam before it is at least as probable, so the loop it closes is too); the nesting holds, since
    the decision depends only on the edge's own probability and the seams before it."""
    candidates = check_edge_array(mesh, candidates, "candidates").astype(bool)
    p = check_edge_array(mesh, probabilities, "probabilities").astype(np.float64)
    ce = np.flatnonzero(candidates & polygon_topology(mesh).eligible)
    state = _Filtration(mesh, distance, min_shell_faces)
    for e in ce[np.lexsort((ce, -p[ce]))].tolist():
        state.sure = p[e] >= keep_small_above
        state.arrive(e)
    return state.seams

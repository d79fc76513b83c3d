"""Cutting a mesh along seams into shells, and the extra cuts that make every shell a topological disc.

A *shell* is a set of faces joined across interior edges that are not seams (``core.mesh.shell_labels``). The cut
mesh gives each shell its own copy of every vertex it touches: face corners at the same source vertex share a cut
vertex exactly when they are joined through a chain of non-seam interior edges around that vertex. A seam edge
whose endpoints are not split by any other seam therefore cuts nothing; :func:`effective_seams` says which seams
really cut.

Any triangle list is cut into manifold, consistently oriented shells (what Blender and xatlas do before
flattening): faces never join across a non-manifold edge, nor across an interior edge whose two faces disagree in
winding (such an edge can only be flattened with one face flipped), and a face that repeats a vertex joins nothing.
A non-manifold vertex (a bow-tie) gets one cut vertex per fan of faces around it by construction, and a cut edge
that would still hold three faces has the fans of its ends split apart. Those splits show in
:func:`effective_seams` like seams; :func:`forced_splits` lists them.
"""

from __future__ import annotations

from dataclasses import dataclass
from functools import cached_property

import numpy as np
import scipy.sparse as sp
from scipy.sparse.csgraph import connected_components

from core.arrays import unique, unique_pairs
from core.errors import GraphSeamError
from core.mesh import Mesh, build_edge_topology, check_edge_array
from core.uv.disc_cuts import closing_cut, handle_cuts


@dataclass(frozen=True, eq=False)
class CutMesh:
    """A mesh cut open along seams.

    Attributes:
        vertices: ``(Vc, 3)`` float64 positions of the cut vertices.
        faces: ``(F, 3)`` int64, face ``f`` of the source mesh over cut vertices (same face order and corners).
        source_vertex: ``(Vc,)`` int64, the source mesh vertex each cut vertex copies.
        shell_of_face: ``(F,)`` int64 shell id, ``0 .. n_shells-1``.
        shell_of_vertex: ``(Vc,)`` int64 shell of each cut vertex (a cut vertex lies in exactly one shell).
        n_shells: number of shells.
        edge_to_source: ``(Ec,)`` int64 canonical source edge id of each cut-mesh edge (over ``topology.edges``).
        diagonal: ``(Ec,)`` bool, the cut-mesh edges that lie on a triangulation diagonal of a source polygon
            (``Mesh.diagonal_edges``), or None when the source has none. The extra cuts avoid them
            (:mod:`core.uv.disc_cuts`), so a polygon mesh keeps its polygons and each polygon stays in one shell.
    """

    vertices: np.ndarray
    faces: np.ndarray
    source_vertex: np.ndarray
    shell_of_face: np.ndarray
    shell_of_vertex: np.ndarray
    n_shells: int
    edge_to_source: np.ndarray
    diagonal: np.ndarray | None = None

    @cached_property
    def topology(self):
        """Edge topology of the cut faces (cut-mesh edges are over cut vertex ids)."""
        return build_edge_topology(self.faces)

    @cached_property
    def shell_stats(self) -> dict:
        """Per shell ``(n_shells,)`` int64 arrays: ``faces``, ``vertices``, ``edges``, ``boundary_loops``,
        ``euler`` (V - E + F) and ``genus`` ((2 - euler - loops) / 2)."""
        topo = self.topology
        n = self.n_shells
        nf = np.bincount(self.shell_of_face, minlength=n)
        nv = np.bincount(self.shell_of_vertex, minlength=n)
        edge_shell = self.shell_of_vertex[topo.edges[:, 0]]
        ne = np.bincount(edge_shell, minlength=n)
        loops = np.zeros(n, dtype=np.int64)
        bnd = topo.boundary
        if bnd.any():
            be = topo.edges[bnd]
            g = sp.coo_matrix((np.ones(len(be)), (be[:, 0], be[:, 1])),
                              shape=(len(self.vertices),) * 2).tocsr()
            _, lab = connected_components(g, directed=False)
            bverts = unique(be)
            # Each boundary component is a loop; count components per shell.
            comp_shell = unique_pairs(np.stack([lab[bverts], self.shell_of_vertex[bverts]], 1))
            loops = np.bincount(comp_shell[:, 1], minlength=n)
        euler = nv - ne + nf
        genus = (2 - euler - loops) // 2
        return {"faces": nf, "vertices": nv, "edges": ne, "boundary_loops": loops, "euler": euler,
                "genus": genus}

    @cached_property
    def is_disc(self) -> np.ndarray:
        """``(n_shells,)`` bool: the shell is a topological disc (one boundary loop, genus 0)."""
        s = self.shell_stats
        return (s["boundary_loops"] == 1) & (s["euler"] == 1)

    @cached_property
    def is_flattenable(self) -> np.ndarray:
        """``(n_shells,)`` bool: genus 0 with at least one boundary loop (a disc, or a disc with holes: both
        have a planar map without further cuts)."""
        s = self.shell_stats
        return (s["boundary_loops"] >= 1) & (s["genus"] == 0)


def _incidence_pairs(mesh: Mesh):
    """For every edge with at least two faces, its first two incidences: ``(edge ids, f1, k1, f2, k2)``."""
    topo = mesh.topology
    e_ids = np.flatnonzero(topo.edge_face_count >= 2)
    start = topo.incidence_ptr[e_ids]
    return (e_ids, topo.incidence_face[start], topo.incidence_corner[start], topo.incidence_face[start + 1],
            topo.incidence_corner[start + 1])


def forced_splits(mesh: Mesh) -> np.ndarray:
    """``(E,)`` bool: edges that never join their faces whatever the seams: non-manifold edges, interior edges
    whose two faces are wound inconsistently, and edges of faces that repeat a vertex."""
    topo = mesh.topology
    out = topo.nonmanifold.copy()
    e_ids, f1, k1, f2, k2 = _incidence_pairs(mesh)
    faces = mesh.faces
    two = topo.edge_face_count[e_ids] == 2
    out[e_ids[two & (faces[f1, k1] == faces[f2, k2])]] = True
    repeat = (faces[:, 0] == faces[:, 1]) | (faces[:, 1] == faces[:, 2]) | (faces[:, 0] == faces[:, 2])
    out[topo.face_edges[repeat].reshape(-1)] = True
    return out


def _corner_vertices(mesh: Mesh, join: np.ndarray) -> np.ndarray:
    """``(3F,)`` cut vertex of each face corner: corners at one source vertex joined across the ``join`` edges
    (each has two faces wound consistently), numbered in order of first corner."""
    e_ids, f1, k1, f2, k2 = _incidence_pairs(mesh)
    sel = join[e_ids]
    f1, k1, f2, k2 = f1[sel], k1[sel], f2[sel], k2[sel]
    # Corner ids 3f+k. In face f1 the edge runs a -> b, in f2 (consistent winding) b -> a.
    rows = np.r_[3 * f1 + k1, 3 * f1 + (k1 + 1) % 3]
    cols = np.r_[3 * f2 + (k2 + 1) % 3, 3 * f2 + k2]
    n_c = 3 * mesh.n_faces
    g = sp.coo_matrix((np.ones(len(rows), dtype=np.int8), (rows, cols)), shape=(n_c, n_c)).tocsr()
    _, corner_vertex = connected_components(g, directed=False)
    n_vc = int(corner_vertex.max()) + 1
    first = np.full(n_vc, n_c, dtype=np.int64)
    np.minimum.at(first, corner_vertex, np.arange(n_c))
    rank = np.empty(n_vc, dtype=np.int64)
    rank[np.argsort(first, kind="stable")] = np.arange(n_vc)
    return rank[corner_vertex]


def cut_mesh(mesh: Mesh, seams: np.ndarray) -> CutMesh:
    """Cut ``mesh`` along ``seams`` ``(E,)`` bool (only manifold interior edges can be seams; boundary edges and
    the :func:`forced_splits` always separate faces)."""
    seams = check_edge_array(mesh, seams, "seams").astype(bool)
    topo = mesh.topology
    n_f = mesh.n_faces
    join = topo.interior & ~seams & ~forced_splits(mesh)
    corner_vertex = _corner_vertices(mesh, join)
    cut_topo = build_edge_topology(corner_vertex.reshape(n_f, 3))
    crowded = cut_topo.edge_face_count > 2
    if crowded.any():
        # A cut edge still shared by three faces (fans that meet again around both ends): split every fan of
        # its end vertices apart, after which each of those faces has its own corner there.
        ends = unique(mesh.faces.reshape(-1)[np.isin(corner_vertex, cut_topo.edges[crowded].reshape(-1))])
        touch = np.isin(mesh.edges, ends).any(axis=1)
        join &= ~touch
        corner_vertex = _corner_vertices(mesh, join)
        cut_topo = build_edge_topology(corner_vertex.reshape(n_f, 3))
    cut_faces = corner_vertex.reshape(n_f, 3)
    n_vc = int(corner_vertex.max()) + 1
    first = np.full(n_vc, 3 * n_f, dtype=np.int64)
    np.minimum.at(first, corner_vertex, np.arange(3 * n_f))
    source_vertex = mesh.faces.reshape(-1)[first]
    # Shells: components of the cut mesh = faces joined across the joined edges.
    e_ids, f1, _, f2, _ = _incidence_pairs(mesh)
    sel = join[e_ids]
    fg = sp.coo_matrix((np.ones(int(sel.sum()), dtype=np.int8), (f1[sel], f2[sel])), shape=(n_f, n_f)).tocsr()
    n_shells, shell_of_face = connected_components(fg, directed=False)
    shell_of_face = shell_of_face.astype(np.int64)
    shell_of_vertex = np.empty(n_vc, dtype=np.int64)
    shell_of_vertex[cut_faces.reshape(-1)] = np.repeat(shell_of_face, 3)
    edge_to_source = np.empty(cut_topo.n_edges, dtype=np.int64)
    edge_to_source[cut_topo.face_edges.reshape(-1)] = topo.face_edges.reshape(-1)
    cm = CutMesh(vertices=mesh.vertices[source_vertex], faces=cut_faces, source_vertex=source_vertex,
                 shell_of_face=shell_of_face, shell_of_vertex=shell_of_vertex, n_shells=int(n_shells),
                 edge_to_source=edge_to_source,
                 diagonal=mesh.diagonal_edges[edge_to_source] if mesh.diagonal_corners.any() else None)
    cm.__dict__["topology"] = cut_topo
    return cm


def effective_seams(mesh: Mesh, cut: CutMesh) -> np.ndarray:
    """``(E,)`` bool: interior source edges whose two faces use different cut vertices at either endpoint,
    i.e. the seams that really open the surface (a lone seam edge with unsplit endpoints cuts nothing)."""
    topo = mesh.topology
    # A source interior edge maps to two cut edges when it is cut, one when it is not.
    counts = np.bincount(cut.edge_to_source, minlength=mesh.n_edges)
    return topo.interior & (counts >= 2)

def make_discs(mesh: Mesh, seams: np.ndarray, shells: np.ndarray | None = None,
               connect_boundaries: bool = False) -> tuple[np.ndarray, np.ndarray, CutMesh]:
    """Add the cut edges that make every shell flattenable (genus 0 with a boundary).

    Closed shells get the two-edge :func:`~core.uv.disc_cuts.closing_cut`; shells of genus > 0 get the handle loops of
    :func:`~core.uv.disc_cuts.handle_cuts`. Shells with several boundary loops and genus 0 are left as they are (a planar map
    with holes exists), unless ``connect_boundaries`` is set for the shells listed in ``shells`` (ids in the cut
    of ``seams``), which are then cut into true discs (used as a fallback when such a shell will not flatten).

    Returns ``(seams + added cuts, added source edge ids (K,) int64 sorted, the final CutMesh)``.
    Raises :class:`GraphSeamError` if a shell still cannot be flattened (it would mean non-manifold input).
    """
    seams = check_edge_array(mesh, seams, "seams").astype(bool) & mesh.topology.interior
    added: list[int] = []
    cut = cut_mesh(mesh, seams)

    def apply(new_cut_edges: list[int]):
        nonlocal seams, cut
        if not new_cut_edges:
            return
        src = cut.edge_to_source[np.asarray(new_cut_edges, dtype=np.int64)]
        src = src[mesh.topology.interior[src] & ~seams[src]]
        seams = seams.copy()
        seams[src] = True
        added.extend(src.tolist())
        cut = cut_mesh(mesh, seams)

    if connect_boundaries and shells is not None and len(shells):
        # Shell ids refer to the cut of the input seams; join each one's boundary loops (handles included).
        st = cut.shell_stats
        apply([e for s in np.asarray(shells).tolist() if st["boundary_loops"][s] >= 1
               for e in handle_cuts(cut, s, connect_boundaries=True)])
    stats = cut.shell_stats
    apply([e for s in np.flatnonzero(stats["boundary_loops"] == 0).tolist() for e in closing_cut(cut, s)])
    stats = cut.shell_stats
    apply([e for s in np.flatnonzero((stats["boundary_loops"] > 0) & (stats["genus"] > 0)).tolist()
           for e in handle_cuts(cut, s)])
    if not cut.is_flattenable.all():
        bad = np.flatnonzero(~cut.is_flattenable)
        st = cut.shell_stats
        s = int(bad[0])
        raise GraphSeamError(f"{mesh.name}: shell {s} cannot be cut into a disc (boundary loops "
                             f"{st['boundary_loops'][s]}, genus {st['genus'][s]}); the mesh is probably "
                             "non-manifold around it")
    return seams, np.unique(np.asarray(added, dtype=np.int64)), cut

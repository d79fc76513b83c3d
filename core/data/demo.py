"""The built-in demo family: procedural creatures whose seams are labelled by construction.

No files are read. Each character is box-modelled as a coarse quad cage (a torso block with limbs, a neck and head
extruded from it: an upright biped with two arms and two legs, or a creature with four or six legs and usually a
tail), its seams are marked on cage edges, and the cage is smoothed by two Catmull-Clark steps; the two children of
a cage seam edge stay seams. The seam style is the same for every character:

- a loop around the root of every limb (legs, arms), the neck and the tail;
- a line along the inside of every limb (legs: towards the body's midplane; arms: the underside) and along the
  underside of neck+head and tail, from the root loop to the tip;
- a line along the middle of the back, from the neck loop to the tail loop (or the rear), and from each limb loop
  a line over the flank to that back line.

So every shell is a disc: each limb is a capped tube slit along one line, and the torso is a sphere whose holes
are joined by a tree of cuts. Each shell is flattened with LSCM and the shells are shelf-packed into the unit
square, so ``mesh.uv_seams`` equals the constructed seams exactly. Proportions, leg count, tail, cage resolution
and quad diagonals vary with the seed, so the family varies in shape and in tessellation.
"""

from __future__ import annotations

import numpy as np

from core.mesh import Mesh, edge_ids, seams_to_cut_flags, shell_labels

SUBDIVISIONS = 2
_NY, _NZ = 4, 3  # torso cage cells across (y) and up (z); the back line runs along y = 2


class _Cage:
    """A quad mesh under construction, with seams as cage vertex pairs."""

    def __init__(self):
        self.points: list[np.ndarray] = []
        self.quads: dict[int, list[int]] = {}
        self.seams: set[tuple[int, int]] = set()
        self._next_quad = 0

    def add_point(self, p) -> int:
        self.points.append(np.asarray(p, dtype=np.float64))
        return len(self.points) - 1

    def add_quad(self, q) -> int:
        self.quads[self._next_quad] = list(q)
        self._next_quad += 1
        return self._next_quad - 1

    def seam(self, a: int, b: int) -> None:
        self.seams.add((min(a, b), max(a, b)))

    def seam_path(self, path) -> None:
        for a, b in zip(path[:-1], path[1:]):
            self.seam(a, b)


def _spherify(u: np.ndarray) -> np.ndarray:
    """Map a point of the cube surface ``[-1, 1]^3`` onto the unit sphere, spreading the lattice evenly."""
    x2, y2, z2 = u * u
    return u * np.sqrt(np.maximum(0.0, 1.0 - np.array([y2 + z2, z2 + x2, x2 + y2]) / 2.0
                                  + np.array([y2 * z2, z2 * x2, x2 * y2]) / 3.0))


def _torso(cage: _Cage, nx: int, size: np.ndarray) -> tuple[dict, dict]:
    """Box surface lattice ``(nx, 4, 3)`` cells scaled to ``size``; returns lattice->vertex and cell->quad maps."""
    dims = (nx, _NY, _NZ)
    ids = {}
    for i in range(nx + 1):
        for j in range(_NY + 1):
            for k in range(_NZ + 1):
                if i in (0, nx) or j in (0, _NY) or k in (0, _NZ):
                    u = 2.0 * np.array([i, j, k]) / dims - 1.0
                    ids[(i, j, k)] = cage.add_point(0.5 * size * (0.3 * u + 0.7 * _spherify(u)))
    cells = {}
    for axis in range(3):
        a1, a2 = [a for a in range(3) if a != axis]
        for side in (0, dims[axis]):
            normal = np.zeros(3)
            normal[axis] = 1.0 if side else -1.0
            for u in range(dims[a1]):
                for v in range(dims[a2]):
                    corners = []
                    for du, dv in ((0, 0), (1, 0), (1, 1), (0, 1)):
                        c = [0, 0, 0]
                        c[axis], c[a1], c[a2] = side, u + du, v + dv
                        corners.append(ids[tuple(c)])
                    p = [cage.points[c] for c in corners]
                    if np.dot(np.cross(p[1] - p[0], p[2] - p[1]), normal) < 0:
                        corners = corners[::-1]
                    cells[(axis, side, u, v)] = cage.add_quad(corners)
    return ids, cells


def _extrude(cage: _Cage, quad_ids: list[int], path: np.ndarray, scales: np.ndarray,
             inside: np.ndarray) -> None:
    """Extrude a patch of quads along ``path (S, 3)`` (offsets from the patch centre) with cross-section
    ``scales (S,)``; marks the root loop and the line from the root loop vertex most along ``inside``."""
    patch = [cage.quads.pop(q) for q in quad_ids]
    directed = {(q[k], q[(k + 1) % 4]) for q in patch for k in range(4)}
    boundary = {a: b for a, b in directed if (b, a) not in directed}
    loop = [next(iter(boundary))]
    while boundary[loop[-1]] != loop[0]:
        loop.append(boundary[loop[-1]])
    patch_vertices = sorted({v for q in patch for v in q})
    centre = np.mean([cage.points[v] for v in patch_vertices], axis=0)
    for a, b in zip(loop, loop[1:] + loop[:1]):
        cage.seam(a, b)
    start = int(np.argmax([np.dot(d, inside) / np.linalg.norm(d) for d in (cage.points[v] - centre for v in loop)]))
    line = [loop[start]]
    ring = loop
    moved = {}
    for s in range(len(path)):
        moved = {v: cage.add_point(centre + path[s] + scales[s] * (cage.points[v] - centre))
                 for v in (patch_vertices if s == len(path) - 1 else loop)}
        new_ring = [moved[v] for v in loop]
        for i in range(len(loop)):
            j = (i + 1) % len(loop)
            cage.add_quad([ring[i], ring[j], new_ring[j], new_ring[i]])
        line.append(new_ring[start])
        ring = new_ring
    for q in patch:
        cage.add_quad([moved[v] for v in q])
    cage.seam_path(line)


def _neck_and_head(cage: _Cage, cells: dict, nx: int, rng: np.random.Generator, angle: float) -> None:
    """Neck and head extruded from the 2x2 cells in the upper middle of the x = nx face, rising by ``angle``."""
    neck_seg = int(rng.integers(2, 5))
    head_seg = 3
    neck_len = rng.uniform(0.5, 1.4)
    head_len = rng.uniform(0.7, 1.2)
    direction = np.array([np.cos(angle), 0.0, np.sin(angle)])
    t = np.linspace(0, 1, neck_seg + 1)[1:]
    neck_path = neck_len * t[:, None] * direction
    head_t = np.linspace(0, 1, head_seg + 1)[1:]
    head_path = neck_path[-1] + head_len * head_t[:, None] * np.array([1.0, 0.0, 0.15])
    head_size = rng.uniform(1.0, 1.6)
    scales = np.r_[np.linspace(0.85, 0.6, neck_seg), head_size * np.array([1.0, 1.05, 0.8])]
    neck_cells = [cells[(0, nx, u, v)] for u in (1, 2) for v in (1, 2)]
    _extrude(cage, neck_cells, np.r_[neck_path, head_path], scales, np.array([0.0, 0.0, -1.0]))


def _biped_cage(rng: np.random.Generator) -> _Cage:
    """An upright character, built in the torso frame of :func:`_creature_cage` (x = head end, z = back) and
    then stood up: legs from the x = 0 face, arms from the flanks near the shoulders, neck and head from x = nx.
    Same seam rules: root loops, inside lines, the back line and lines from each limb loop to it."""
    cage = _Cage()
    nx = int(rng.integers(4, 7))
    size = np.array([rng.uniform(1.6, 2.3), rng.uniform(1.1, 1.5), rng.uniform(0.6, 0.9)])
    ids, cells = _torso(cage, nx, size)
    top = _NZ
    cage.seam_path([ids[(i, 2, top)] for i in range(nx + 1)])
    leg_len = rng.uniform(1.8, 2.6)
    leg_thick = rng.uniform(1.0, 1.4)
    for y in (0, _NY - 1):
        segments = int(rng.integers(4, 7))
        t = np.linspace(0, 1, segments + 1)[1:]
        splay = (-1 if y == 0 else 1) * rng.uniform(0.0, 0.35)
        knee = rng.uniform(0.0, 0.3)
        path = np.stack([-leg_len * t, splay * t, -knee * np.sin(np.pi * t)], axis=1)
        scales = leg_thick * (1 - 0.3 * t)
        scales[-1] *= 1.25
        _extrude(cage, [cells[(0, 0, y, 1)]], path, scales, np.array([0.0, 1.0 if y == 0 else -1.0, 0.0]))
        corner = 1 if y == 0 else _NY - 1
        cage.seam_path([ids[(0, corner, 2)], ids[(0, corner, top)], ids[(0, 2, top)]])
    arm_len = rng.uniform(1.4, 2.2)
    arm_thick = rng.uniform(0.8, 1.2)
    droop = rng.uniform(0.3, 1.1)
    for side in (0, _NY):
        segments = int(rng.integers(4, 7))
        t = np.linspace(0, 1, segments + 1)[1:]
        sign = -1.0 if side == 0 else 1.0
        direction = np.array([-np.sin(droop), sign * np.cos(droop), 0.0])
        path = arm_len * t[:, None] * direction + np.outer(np.sin(np.pi * t), [0.0, 0.0, -0.15])
        scales = arm_thick * (1 - 0.35 * t)
        scales[-1] *= 1.2  # a hand
        _extrude(cage, [cells[(1, side, nx - 2, 1)]], path, scales, np.array([-1.0, 0.0, 0.0]))
        step = 1 if side == 0 else -1
        line = [ids[(nx - 2, side, 2)], ids[(nx - 2, side, top)]]
        line += [ids[(nx - 2, j, top)] for j in range(side + step, 2 + step, step)]
        cage.seam_path(line)
    _neck_and_head(cage, cells, nx, rng, angle=rng.uniform(-0.15, 0.15))
    # Stand it up: torso x -> world z (up), torso z (back) -> world -x; a rotation, so orientation is kept.
    cage.points = [np.array([-p[2], p[1], p[0]]) for p in cage.points]
    return cage


def _creature_cage(rng: np.random.Generator) -> _Cage:
    cage = _Cage()
    n_legs = int(rng.choice([4, 4, 6]))
    nx = int(rng.integers(7, 9)) if n_legs == 6 else int(rng.integers(5, 8))
    length = rng.uniform(2.0, 3.2) * (1.25 if n_legs == 6 else 1.0)
    size = np.array([length, rng.uniform(0.9, 1.3), rng.uniform(0.7, 1.1)])
    ids, cells = _torso(cage, nx, size)
    top = _NZ
    # Back line along the top middle, front (neck) to rear (tail).
    cage.seam_path([ids[(i, 2, top)] for i in range(nx + 1)])
    leg_len = rng.uniform(1.0, 2.0)
    leg_thick = rng.uniform(1.0, 1.5)
    leg_x = [1, nx - 2] if n_legs == 4 else [1, nx // 2, nx - 2]
    for x in leg_x:
        for y in (0, _NY - 1):
            segments = int(rng.integers(3, 6))
            t = np.linspace(0, 1, segments + 1)[1:]
            splay = (-1 if y == 0 else 1) * rng.uniform(0.0, 0.3)
            knee = rng.uniform(-0.25, 0.25)
            path = np.stack([knee * np.sin(np.pi * t), splay * t, -leg_len * t], axis=1)
            scales = leg_thick * (1 - 0.35 * t)
            scales[-1] *= 1.3  # a foot
            inside = np.array([0.0, 1.0 if y == 0 else -1.0, 0.0])
            _extrude(cage, [cells[(2, 0, x, y)]], path, scales, inside)
            # Flank line from the leg's rear outer corner up to the back line.
            j_side = 0 if y == 0 else _NY
            step = 1 if y == 0 else -1
            flank = [ids[(x, j_side, k)] for k in range(top + 1)]
            flank += [ids[(x, j, top)] for j in range(j_side + step, 2 + step, step)]
            cage.seam_path(flank)
    _neck_and_head(cage, cells, nx, rng, angle=rng.uniform(0.3, 1.0))
    # Tail from the upper rear, or none.
    if rng.random() < 0.75:
        tail_seg = int(rng.integers(3, 6))
        t = np.linspace(0, 1, tail_seg + 1)[1:]
        tail_len = rng.uniform(0.8, 2.2)
        lift = rng.uniform(-0.3, 0.8)
        path = np.stack([-tail_len * t, np.zeros_like(t), lift * t ** 2], axis=1)
        tail_cells = [cells[(0, 0, u, v)] for u in (1, 2) for v in (1, 2)]
        _extrude(cage, tail_cells, path, np.linspace(0.7, 0.15, tail_seg), np.array([0.0, 0.0, -1.0]))
    return cage


def catmull_clark(points: np.ndarray, quads: np.ndarray, seams: np.ndarray) -> tuple[np.ndarray, np.ndarray,
                                                                                       np.ndarray]:
    """One Catmull-Clark step on a closed quad mesh.

    Args:
        points: ``(V, 3)``; quads: ``(Q, 4)`` counter-clockwise; seams: ``(K, 2)`` vertex pairs on the cage.

    Returns ``(points (V+E+Q, 3), quads (4Q, 4), seams (2K, 2))``: new vertices are the old ones, then one per
    edge, then one per face; each seam edge becomes its two halves.
    """
    n_v, n_q = len(points), len(quads)
    a = quads.reshape(-1)
    b = np.roll(quads, -1, axis=1).reshape(-1)
    key = np.minimum(a, b) * n_v + np.maximum(a, b)
    edge_keys, corner_edge = np.unique(key, return_inverse=True)
    corner_edge = corner_edge.reshape(n_q, 4)
    edges = np.stack([edge_keys // n_v, edge_keys % n_v], axis=1)
    n_e = len(edges)
    face_pts = points[quads].mean(axis=1)
    edge_face_sum = np.zeros((n_e, 3))
    np.add.at(edge_face_sum, corner_edge.reshape(-1), np.repeat(face_pts, 4, axis=0))
    edge_pts = (points[edges[:, 0]] + points[edges[:, 1]] + edge_face_sum) / 4.0
    valence = np.bincount(edges.reshape(-1), minlength=n_v).astype(np.float64)
    face_avg = np.zeros((n_v, 3))
    np.add.at(face_avg, a, np.repeat(face_pts, 4, axis=0))
    face_avg /= valence[:, None]
    mid = (points[edges[:, 0]] + points[edges[:, 1]]) / 2.0
    mid_avg = np.zeros((n_v, 3))
    np.add.at(mid_avg, edges[:, 0], mid)
    np.add.at(mid_avg, edges[:, 1], mid)
    mid_avg /= valence[:, None]
    n = valence[:, None]
    vert_pts = (face_avg + 2.0 * mid_avg + (n - 3.0) * points) / n
    new_points = np.concatenate([vert_pts, edge_pts, face_pts])
    e_id = n_v + corner_edge
    f_id = n_v + n_e + np.arange(n_q)
    new_quads = np.concatenate([
        np.stack([quads[:, k], e_id[:, k], f_id, e_id[:, (k - 1) % 4]], axis=1) for k in range(4)])
    seam_keys = np.minimum(seams[:, 0], seams[:, 1]) * n_v + np.maximum(seams[:, 0], seams[:, 1])
    seam_edge = np.searchsorted(edge_keys, seam_keys)
    new_seams = np.concatenate([np.stack([seams[:, 0], n_v + seam_edge], axis=1),
                                np.stack([seams[:, 1], n_v + seam_edge], axis=1)])
    return new_points, new_quads, new_seams


def _signed_areas(tri: np.ndarray) -> np.ndarray:
    d1, d2 = tri[:, 1] - tri[:, 0], tri[:, 2] - tri[:, 0]
    return 0.5 * (d1[:, 0] * d2[:, 1] - d1[:, 1] * d2[:, 0])


def _tutte_slim(verts: np.ndarray, faces: np.ndarray, loop: np.ndarray, iterations: int = 8) -> np.ndarray:
    """Flip-free flattening of a disc: Tutte's embedding (uniform weights, boundary on a circle), then a few
    SLIM steps (which never create flips) to bring the distortion down. Used where LSCM folded a triangle."""
    import igl
    import scipy.sparse as sp
    from scipy.sparse.linalg import spsolve

    n = len(verts)
    e = np.concatenate([faces[:, [0, 1]], faces[:, [1, 2]], faces[:, [2, 0]]])
    adj = sp.coo_matrix((np.ones(len(e)), (e[:, 0], e[:, 1])), shape=(n, n)).tocsr()
    adj = ((adj + adj.T) > 0).astype(np.float64)
    lap = sp.diags(np.asarray(adj.sum(axis=1)).ravel()) - adj
    circle = igl.map_vertices_to_circle(verts, loop)
    free = np.setdiff1d(np.arange(n), loop)
    uv = np.zeros((n, 2))
    uv[loop] = circle
    rhs = -lap[free][:, loop] @ circle
    uv[free] = np.column_stack([spsolve(lap[free][:, free].tocsc(), rhs[:, k]) for k in range(2)])
    if (_signed_areas(uv[faces]) < 0).mean() > 0.5:
        uv[:, 1] *= -1
    data = igl.slim_precompute(verts, faces, uv, igl.MappingEnergyType.SYMMETRIC_DIRICHLET,
                               np.zeros(0, np.int64), np.zeros((0, 2)), 0.0)
    return np.asarray(igl.slim_solve(data, iterations))


def _flatten_shells(mesh: Mesh, seams: np.ndarray) -> np.ndarray:
    """Corner UVs ``(F, 3, 2)``: each shell (a disc) flattened by LSCM, area-normalized, shelf-packed."""
    import igl

    n_shells, shell = shell_labels(mesh, seams)
    cut_v, cut_f, _ = igl.cut_mesh(mesh.vertices, mesh.faces, seams_to_cut_flags(mesh, seams).astype(np.int64))
    cut_f = np.asarray(cut_f, dtype=np.int64)
    charts = []
    for s in range(n_shells):
        faces = np.nonzero(shell == s)[0]
        used, local = np.unique(cut_f[faces], return_inverse=True)
        local = local.reshape(-1, 3)
        verts = np.asarray(cut_v)[used]
        loop = igl.boundary_loop(local)
        if len(loop) < 3:
            raise RuntimeError(f"demo shell {s} is not a disc")
        far = loop[int(np.argmax(np.linalg.norm(verts[loop] - verts[loop[0]], axis=1)))]
        uv, _ = igl.lscm(verts, local, np.array([loop[0], far], dtype=np.int64),
                         np.array([[0.0, 0.0], [1.0, 0.0]]))
        if (_signed_areas(uv[local]) <= 0).any():
            uv = _tutte_slim(verts, local, loop)
        tri = uv[local]
        uv_area = np.abs(_signed_areas(tri)).sum()
        uv = uv * np.sqrt(mesh.face_areas[faces].sum() / max(uv_area, 1e-300))
        uv -= uv.min(axis=0)
        charts.append((faces, local, uv))
    # Shelf packing, tallest first, into a square-ish strip, then scaled into the unit square.
    order = sorted(range(n_shells), key=lambda i: -charts[i][2][:, 1].max())
    total = sum(c[2].max(axis=0).prod() for c in charts)
    width = max(np.sqrt(total) * 1.3, max(c[2][:, 0].max() for c in charts))
    gap = 0.02 * width
    x = y = shelf_h = 0.0
    corner_uvs = np.zeros((mesh.n_faces, 3, 2))
    for i in order:
        faces, local, uv = charts[i]
        w, h = uv.max(axis=0)
        if x > 0 and x + w > width:
            x, y, shelf_h = 0.0, y + shelf_h + gap, 0.0
        corner_uvs[faces] = (uv + [x, y])[local]
        x += w + gap
        shelf_h = max(shelf_h, h)
    return corner_uvs / max(width, y + shelf_h)


def demo_character(seed: int = 0) -> Mesh:
    """One demo creature: a closed genus-0 triangle mesh (about 5k-15k faces) with corner UVs whose
    ``uv_seams`` are the constructed seams; ``metadata["constructed_seams"]`` holds them ``(E,)`` bool."""
    rng = np.random.default_rng([20260, int(seed)])
    kind = "biped" if rng.random() < 0.5 else "creature"
    cage = _biped_cage(rng) if kind == "biped" else _creature_cage(rng)
    quad_ids = sorted(cage.quads)
    points = np.array(cage.points)
    quads = np.array([cage.quads[q] for q in quad_ids], dtype=np.int64)
    seams = np.array(sorted(cage.seams), dtype=np.int64)
    # Drop the torso vertices that sat inside an extruded patch (they moved to the cap).
    used, quads = np.unique(quads, return_inverse=True)
    quads = quads.reshape(-1, 4)
    remap = np.full(len(points), -1, dtype=np.int64)
    remap[used] = np.arange(len(used))
    points, seams = points[used], remap[seams]
    for _ in range(SUBDIVISIONS):
        points, quads, seams = catmull_clark(points, quads, seams)
    # Triangulate each quad along a random diagonal (varied tessellation); the diagonal is never a seam.
    flip = rng.random(len(quads)) < 0.5
    q = np.where(flip[:, None], np.roll(quads, -1, axis=1), quads)
    faces = np.concatenate([q[:, [0, 1, 2]], q[:, [0, 2, 3]]])
    diag = np.zeros(faces.shape, dtype=bool)
    diag[: len(q), 2] = True
    diag[len(q):, 0] = True
    # Interleave the two halves of each quad so that neighbours in the face list are neighbours on the surface.
    order = np.arange(2 * len(q)).reshape(2, -1).T.reshape(-1)
    faces, diag = faces[order], diag[order]
    mesh = Mesh(points, faces, diagonal_corners=diag, name=f"demo_{kind}_{seed}")
    seam_edges = np.zeros(mesh.n_edges, dtype=bool)
    seam_edges[edge_ids(mesh, seams)] = True
    corner_uvs = _flatten_shells(mesh, seam_edges)
    out = Mesh(points, faces, corner_uvs=corner_uvs, diagonal_corners=diag, name=f"demo_{kind}_{seed}",
               metadata={"constructed_seams": seam_edges, "seed": int(seed), "kind": kind})
    return out


def demo_family(count: int, seed: int = 0) -> list[Mesh]:
    """``count`` demo creatures; creature ``i`` is ``demo_character(seed * 100003 + i)`` (any subset reproducible)."""
    if count < 0:
        raise ValueError(f"count must be >= 0, got {count}")
    return [demo_character(int(seed) * 100003 + i) for i in range(count)]

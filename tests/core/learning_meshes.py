"""Small labelled meshes for the learning tests: subdivided cubes with one UV chart per side.

The seams of such a cube are exactly its 12 sharp edges (``4 * 3 * n`` of ``18 n^2`` edges), which a seam
network can learn in a few epochs from the dihedral angle, so training tests stay fast and can assert quality.
"""

from __future__ import annotations

import numpy as np

from core.mesh import Mesh


def uv_cube(n: int = 4, size: float = 1.0, noise: float = 0.0, seed: int = 0, name: str | None = None) -> Mesh:
    """A closed cube with ``n x n`` quads (two triangles each) per side; each side is its own UV chart."""
    axes = [(0, 1, 2, 1.0), (0, 1, 2, -1.0), (1, 2, 0, 1.0), (1, 2, 0, -1.0), (2, 0, 1, 1.0), (2, 0, 1, -1.0)]
    positions, faces = [], []
    t = np.linspace(-1.0, 1.0, n + 1)
    for side, (a, b, c, sign) in enumerate(axes):
        grid = np.zeros((n + 1, n + 1, 3))
        uu, vv = np.meshgrid(t, t, indexing="ij")
        grid[..., a], grid[..., b], grid[..., c] = uu, vv, sign
        base = len(positions) * 0 + sum(len(p) for p in positions)
        positions.append(grid.reshape(-1, 3))
        for i in range(n):
            for j in range(n):
                q = [base + i * (n + 1) + j, base + (i + 1) * (n + 1) + j, base + (i + 1) * (n + 1) + j + 1,
                     base + i * (n + 1) + j + 1]
                tris = [(q[0], q[1], q[2]), (q[0], q[2], q[3])] if sign > 0 else [(q[0], q[2], q[1]), (q[0], q[3], q[2])]
                for tri in tris:
                    faces.append(tri)
    p = np.concatenate(positions)
    faces = np.asarray(faces)
    # Chart UVs: the side's own (u, v) shifted by the side index, so neighbouring sides never share UV values.
    chart = np.repeat(np.arange(6), 2 * n * n)
    uv = np.empty((len(faces), 3, 2))
    for side, (a, b, c, sign) in enumerate(axes):
        sel = chart == side
        uv[sel, :, 0] = (p[faces[sel]][..., a] + 1) / 2 + 2 * side
        uv[sel, :, 1] = (p[faces[sel]][..., b] + 1) / 2
    # Weld the sides into one closed surface.
    key = np.round(p * 1e6).astype(np.int64)
    _, first, inverse = np.unique(key, axis=0, return_index=True, return_inverse=True)
    vertices = p[first] * size / 2
    faces = inverse.reshape(-1)[faces]
    if noise:
        vertices = vertices + np.random.default_rng(seed).normal(scale=noise * size / n, size=vertices.shape)
    return Mesh(vertices=vertices, faces=faces, corner_uvs=uv, name=name or f"cube_{n}_{seed}")


def labelled_cubes(count: int, n: int = 4, noise: float = 0.02, seed: int = 0) -> list[tuple[Mesh, np.ndarray]]:
    out = []
    for i in range(count):
        m = uv_cube(n=n, size=1.0 + 0.3 * i, noise=noise, seed=seed + i, name=f"cube_{seed + i}")
        out.append((m, m.uv_seams.copy()))
    return out

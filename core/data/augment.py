"""Augmentation: noisy copies of a labelled mesh with its labels (UVs) unchanged (paper section 6.1).

Noise model: in each copy, ``round(fraction * V)`` vertices are picked at random (without repetition) and each of
their three coordinates gets an independent Gaussian offset ``N(mean, std**2) * h``, where ``h`` is the mesh's mean
edge length (:attr:`core.mesh.Mesh.mean_edge_length`). So ``std = 0.1`` moves picked vertices by about a tenth of
an edge: the numbers mean the same on a 1-unit model and on a 200-unit one. Topology, face-corner UVs, groups and
triangulation diagonals are untouched, so every copy has exactly the seams of the original.
"""

from __future__ import annotations

import numpy as np

from core.errors import GraphSeamError, MeshError
from core.mesh import Mesh


def check_augment_args(copies: int, fraction: float, mean: float, std: float) -> None:
    if int(copies) != copies or copies < 1:
        raise GraphSeamError(f"copies must be a whole number >= 1, got {copies}")
    if not (0.0 <= fraction <= 1.0):
        raise GraphSeamError(f"fraction must be in [0, 1] (the share of vertices moved), got {fraction}")
    if not np.isfinite(mean) or not np.isfinite(std) or std < 0:
        raise GraphSeamError(f"noise needs a finite mean and a finite std >= 0, got mean={mean}, std={std}")


def augment(mesh: Mesh, copies: int, fraction: float, mean: float, std: float, seed: int = 0) -> list[Mesh]:
    """``copies`` noisy copies of ``mesh`` (see the module docstring for the noise model).

    Args:
        mesh: a labelled mesh (with ``corner_uvs``).
        copies: number of copies.
        fraction: share of vertices moved in each copy, in [0, 1].
        mean, std: Gaussian noise per coordinate, in units of the mean edge length.
        seed: copy ``i`` depends only on ``(seed, i)``.

    Returns meshes named ``<name>#aug<i>`` with ``metadata["augment"]`` recording the parameters and the moved
    vertices. Raises :class:`MeshError` for a mesh without labels, :class:`GraphSeamError` for bad parameters.
    """
    if not mesh.has_uvs:
        raise MeshError(mesh.name, "has no UV map, so there are no seam labels to carry into augmented copies")
    check_augment_args(copies, fraction, mean, std)
    scale = mesh.mean_edge_length
    n_moved = int(round(fraction * mesh.n_vertices))
    out = []
    for i in range(int(copies)):
        rng = np.random.default_rng([int(seed), i])
        moved = np.sort(rng.choice(mesh.n_vertices, size=n_moved, replace=False))
        vertices = mesh.vertices.copy()
        vertices[moved] += rng.normal(mean, std, size=(n_moved, 3)) * scale
        copy = mesh.with_vertices(vertices, name=f"{mesh.name}#aug{i}")
        copy.metadata["augment"] = {"copy": i, "seed": int(seed), "fraction": float(fraction), "mean": float(mean),
                                    "std": float(std), "unit": "mean edge length", "mean_edge_length": scale,
                                    "moved_vertices": moved}
        out.append(copy)
    return out

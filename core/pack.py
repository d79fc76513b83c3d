"""Packing flattened shells into the unit square with xatlas.

Each shell is first turned (a rotation, never a mirror) so its minimum-area bounding rectangle is axis aligned
and taller than wide; xatlas then packs the charts with ``rotate_charts`` off, which in xatlas 0.0.11 still
allows 180° turns but never mirrors (checked after packing: any shell whose orientation came back reversed is
mirrored back in place). The texel density is uniform: xatlas scales every chart by the same factor, and the
atlas is scaled isotropically into the unit square (its longer side becomes 1).
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
import xatlas
from scipy.spatial import ConvexHull, QhullError

from .flatten import signed_areas


@dataclass(frozen=True)
class PackOptions:
    """``padding`` in texels of an atlas ``resolution`` texels wide; ``rotate``: align shells to their
    minimum-area bounding rectangle before packing."""

    padding: int = 2
    resolution: int = 1024
    rotate: bool = True


def _min_area_rotation(points: np.ndarray) -> np.ndarray:
    """2x2 rotation that makes the minimum-area bounding rectangle of ``points`` axis aligned, height >= width."""
    try:
        hull = points[ConvexHull(points).vertices]
    except (QhullError, ValueError):
        return np.eye(2)
    edges = np.roll(hull, -1, axis=0) - hull
    ang = np.unique(np.mod(np.arctan2(edges[:, 1], edges[:, 0]), np.pi / 2))
    c, s = np.cos(ang), np.sin(ang)
    # Rotate by -ang: x' = c x + s y, y' = -s x + c y.
    xs = hull[:, 0][None] * c[:, None] + hull[:, 1][None] * s[:, None]
    ys = -hull[:, 0][None] * s[:, None] + hull[:, 1][None] * c[:, None]
    w = xs.max(1) - xs.min(1)
    h = ys.max(1) - ys.min(1)
    k = int(np.argmin(w * h))
    rot = np.array([[c[k], s[k]], [-s[k], c[k]]])
    if w[k] > h[k]:
        rot = np.array([[0.0, -1.0], [1.0, 0.0]]) @ rot
    return rot


def rotate_shells(uv: np.ndarray, shell_of_vertex: np.ndarray, n_shells: int) -> np.ndarray:
    """Turn each shell to its minimum-area bounding rectangle (rotation only)."""
    out = uv.copy()
    order = np.argsort(shell_of_vertex, kind="stable")
    bounds = np.searchsorted(shell_of_vertex[order], np.arange(n_shells + 1))
    for s in range(n_shells):
        idx = order[bounds[s]:bounds[s + 1]]
        if len(idx) >= 3:
            out[idx] = uv[idx] @ _min_area_rotation(uv[idx]).T
    return out


def pack(uv: np.ndarray, faces: np.ndarray, shell_of_face: np.ndarray, shell_of_vertex: np.ndarray,
         n_shells: int, options: PackOptions = PackOptions()) -> tuple[np.ndarray, float]:
    """Pack shells laid out at any positions (``uv (Vc,2)`` over cut vertices, ``faces (F,3)``) into the unit
    square. Returns ``(corner_uvs (F,3,2), utilization)`` where utilization = UV area covered / 1."""
    if options.rotate:
        uv = rotate_shells(uv, shell_of_vertex, n_shells)
    atlas = xatlas.Atlas()
    atlas.add_uv_mesh(np.ascontiguousarray(uv, dtype=np.float32), np.ascontiguousarray(faces, dtype=np.uint32))
    po = xatlas.PackOptions()
    po.rotate_charts = False
    po.rotate_charts_to_axis = False
    po.padding = int(options.padding)
    po.resolution = int(options.resolution)
    po.bilinear = True
    atlas.generate(xatlas.ChartOptions(), po)
    _, indices, packed = atlas[0]
    if len(indices) != len(faces):
        raise RuntimeError(f"xatlas returned {len(indices)} faces for {len(faces)}")
    corner = packed[indices].astype(np.float64) * np.array([atlas.width, atlas.height], dtype=np.float64)
    corner /= float(max(atlas.width, atlas.height))
    # Never mirrored: restore any shell whose orientation came back reversed, in place within its box.
    before = np.bincount(shell_of_face, weights=signed_areas(uv, faces), minlength=n_shells)
    a = corner[:, 1] - corner[:, 0]
    b = corner[:, 2] - corner[:, 0]
    after = np.bincount(shell_of_face, weights=0.5 * (a[:, 0] * b[:, 1] - a[:, 1] * b[:, 0]), minlength=n_shells)
    for s in np.flatnonzero(np.sign(before) * np.sign(after) < 0).tolist():
        m = shell_of_face == s
        u = corner[m][..., 0]
        corner[m, :, 0] = u.min() + u.max() - u
    corner = np.clip(corner, 0.0, 1.0)
    a = corner[:, 1] - corner[:, 0]
    b = corner[:, 2] - corner[:, 0]
    utilization = float(np.abs(0.5 * (a[:, 0] * b[:, 1] - a[:, 1] * b[:, 0])).sum())
    return corner, utilization

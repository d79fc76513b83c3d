"""Packing flattened shells into the unit square with xatlas.

Each shell is first turned (a rotation, never a mirror) so its minimum-area bounding rectangle is axis aligned
and taller than wide; xatlas then packs the charts with ``rotate_charts`` off (xatlas 0.0.11 may still turn a
chart by 180°). xatlas only chooses placements: each shell's placement is read back as a rotation and a
translation, applied with one common scale to the float64 UVs (see :func:`pack`), so a shell is never mirrored
and the texel density is uniform; the atlas is scaled isotropically into the unit square. The largest shell is
also tried at its smallest bounding square (which sets the scale when one shell dominates a square atlas), and
the better of the two packings is kept (``bench/results/packing.md``: on the MakeHuman body and proxies this
reaches the bound of any square packing).
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
import xatlas
from scipy.spatial import ConvexHull, QhullError


@dataclass(frozen=True)
class PackOptions:
    """``padding`` in texels of an atlas ``resolution`` texels wide; ``rotate``: align shells to their
    minimum-area bounding rectangle before packing; ``square`` (with ``rotate``, in :func:`pack`): also try the
    largest shell at its smallest bounding square and keep the better packing."""

    padding: int = 2
    resolution: int = 1024
    rotate: bool = True
    square: bool = True


def _min_area_rotation(points: np.ndarray) -> np.ndarray:
    """2x2 rotation that makes the minimum-area bounding rectangle of ``points`` axis aligned, height >= width."""
    try:
        hull = points[ConvexHull(points).vertices]
    except (QhullError, ValueError):
        return np.eye(2)
    edges = np.roll(hull, -1, axis=0) - hull
    ang = np.unique(np.mod(np.arctan2(edges[:, 1], edges[:, 0]), np.pi / 2))
    c, s = np.cos(ang), np.sin(ang)
    # Rotate by -ang: x' = c x + s y, y' = -s x + c y; in blocks of angles, so a large hull (a fine shell's
    # outline has thousands of hull vertices) never builds an angles x hull array of hundreds of MB.
    w, h = np.empty(len(ang)), np.empty(len(ang))
    step = max(1, 2 ** 22 // max(len(hull), 1))
    for i in range(0, len(ang), step):
        cb, sb = c[i:i + step, None], s[i:i + step, None]
        xs = hull[:, 0][None] * cb + hull[:, 1][None] * sb
        ys = -hull[:, 0][None] * sb + hull[:, 1][None] * cb
        w[i:i + step] = xs.max(1) - xs.min(1)
        h[i:i + step] = ys.max(1) - ys.min(1)
    k = int(np.argmin(w * h))
    rot = np.array([[c[k], s[k]], [-s[k], c[k]]])
    if w[k] > h[k]:
        rot = np.array([[0.0, -1.0], [1.0, 0.0]]) @ rot
    return rot


def _hull(points: np.ndarray) -> np.ndarray:
    try:
        return points[ConvexHull(points).vertices]
    except (QhullError, ValueError):
        return points


def _max_side(hull: np.ndarray, ang: np.ndarray) -> np.ndarray:
    """Largest bounding-box side of ``hull`` turned by each of ``ang``."""
    c, s = np.cos(ang)[:, None], np.sin(ang)[:, None]
    xs = hull[:, 0][None] * c + hull[:, 1][None] * s
    ys = -hull[:, 0][None] * s + hull[:, 1][None] * c
    return np.maximum(xs.max(1) - xs.min(1), ys.max(1) - ys.min(1))


def min_square_rotation(points: np.ndarray) -> tuple[np.ndarray, float]:
    """``(rotation 2x2, side)``: the turn of ``points`` whose axis-aligned bounding square is smallest (a square
    atlas holds a dominant shell best this way, not at its minimum-area rectangle). Angles every 0.25 degrees,
    then refined around the best by ternary steps."""
    hull = _hull(points)
    ang = np.linspace(0.0, np.pi / 2, 361, endpoint=False)
    side = _max_side(hull, ang)
    k = int(np.argmin(side))
    a, b = ang[k] - np.pi / 720, ang[k] + np.pi / 720
    for _ in range(20):
        m1, m2 = a + (b - a) / 3, b - (b - a) / 3
        s1, s2 = _max_side(hull, np.array([m1, m2]))
        a, b = (a, m2) if s1 <= s2 else (m1, b)
    t = 0.5 * (a + b)
    best = float(_max_side(hull, np.array([t]))[0])
    if best > side[k]:
        t, best = ang[k], float(side[k])
    c, s_ = np.cos(t), np.sin(t)
    return np.array([[c, s_], [-s_, c]]), best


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


def shelf_pack(uv: np.ndarray, faces: np.ndarray, shell_of_face: np.ndarray, shell_of_vertex: np.ndarray,
               n_shells: int, options: PackOptions = PackOptions()) -> tuple[np.ndarray, float]:
    """A fast shelf packer (for live previews): shells sorted by height, placed left to right in rows of a width
    chosen so the result is about square, then scaled isotropically into the unit square. Translations only
    (after the optional minimum-area rotation), so shapes, orientation and texel density are kept exactly.
    Returns ``(corner_uvs (F,3,2), utilization)``."""
    if options.rotate:
        uv = rotate_shells(uv, shell_of_vertex, n_shells)
    lo = np.full((n_shells, 2), np.inf)
    hi = np.full((n_shells, 2), -np.inf)
    np.minimum.at(lo, shell_of_vertex, uv)
    np.maximum.at(hi, shell_of_vertex, uv)
    size = hi - lo
    total = float(np.prod(size, axis=1).sum())
    gap_frac = options.padding / max(options.resolution, 1)
    gap = gap_frac * np.sqrt(max(total, 1e-300)) * 1.2
    width = max(float(size[:, 0].max()), np.sqrt(max(total, 1e-300)) * 1.15)
    order = np.argsort(-size[:, 1], kind="stable")
    origin = np.zeros((n_shells, 2))
    x = y = row_h = 0.0
    for s in order.tolist():
        w, h = size[s]
        if x > 0 and x + w > width:
            y += row_h + gap
            x = row_h = 0.0
        origin[s] = (x + gap, y + gap)
        x += w + gap
        row_h = max(row_h, h)
    placed = uv - lo[shell_of_vertex] + origin[shell_of_vertex]
    ext = float(max(placed.max(0).max() + gap, 1e-300))
    placed /= ext
    corner = placed[faces]
    a = corner[:, 1] - corner[:, 0]
    b = corner[:, 2] - corner[:, 0]
    return corner, float(np.abs(0.5 * (a[:, 0] * b[:, 1] - a[:, 1] * b[:, 0])).sum())


def _spread(uv: np.ndarray, shell_of_vertex: np.ndarray, n_shells: int) -> np.ndarray:
    """Lay shells out on a grid of disjoint cells (xatlas merges charts whose UVs overlap)."""
    lo = np.full((n_shells, 2), np.inf)
    hi = np.full((n_shells, 2), -np.inf)
    np.minimum.at(lo, shell_of_vertex, uv)
    np.maximum.at(hi, shell_of_vertex, uv)
    cell = float((hi - lo).max()) * 1.1 + 1e-9
    cols = int(np.ceil(np.sqrt(n_shells)))
    idx = np.arange(n_shells)
    origin = np.stack([idx % cols, idx // cols], 1) * cell
    return uv - lo[shell_of_vertex] + origin[shell_of_vertex]


def pack(uv: np.ndarray, faces: np.ndarray, shell_of_face: np.ndarray, shell_of_vertex: np.ndarray,
         n_shells: int, options: PackOptions = PackOptions()) -> tuple[np.ndarray, float]:
    """Pack shells laid out at any positions (``uv (Vc,2)`` over cut vertices, ``faces (F,3)``) into the unit
    square. Returns ``(corner_uvs (F,3,2), utilization)`` where utilization = UV area covered / 1.

    xatlas only decides where each shell goes: the placement is read back as one rotation + translation per
    shell (a least-squares fit, which cannot mirror) with one common scale, and applied to the float64 UVs, so
    packing never changes a shell's shape or orientation.

    With ``options.rotate``, every shell is turned to its minimum-area rectangle; the largest shell is also tried
    turned to its smallest bounding square instead (when that square is at least 1 % smaller), and the packing
    with the higher utilization is kept: when one shell dominates, the square it needs sets the atlas' scale.
    """
    if not options.rotate:
        return _xatlas_pack(uv, faces, shell_of_face, shell_of_vertex, n_shells, options)
    uv = rotate_shells(uv, shell_of_vertex, n_shells)
    best = _xatlas_pack(uv, faces, shell_of_face, shell_of_vertex, n_shells, options)
    alt = _dominant_square(uv, faces, shell_of_face, shell_of_vertex, n_shells) if options.square else None
    if alt is not None:
        other = _xatlas_pack(alt, faces, shell_of_face, shell_of_vertex, n_shells, options)
        if other[1] > best[1]:
            best = other
    return best


def _dominant_square(uv, faces, shell_of_face, shell_of_vertex, n_shells) -> np.ndarray | None:
    """``uv`` with the largest shell (by UV area) turned to its smallest bounding square, or None when that
    square is not at least 1 % smaller than the one of its current turn."""
    corner = uv[faces]
    a, b = corner[:, 1] - corner[:, 0], corner[:, 2] - corner[:, 0]
    areas = np.bincount(shell_of_face, weights=np.abs(a[:, 0] * b[:, 1] - a[:, 1] * b[:, 0]), minlength=n_shells)
    idx = np.flatnonzero(shell_of_vertex == int(np.argmax(areas)))
    if len(idx) < 3:
        return None
    pts = uv[idx]
    rot, side = min_square_rotation(pts)
    if side >= 0.99 * float((pts.max(0) - pts.min(0)).max()):
        return None
    out = uv.copy()
    out[idx] = pts @ rot.T
    return out


def _xatlas_pack(uv, faces, shell_of_face, shell_of_vertex, n_shells, options) -> tuple[np.ndarray, float]:
    """xatlas' placement of the shells as they are turned (rotation of charts off), applied to ``uv``."""
    spread = _spread(uv, shell_of_vertex, n_shells)
    atlas = xatlas.Atlas()
    atlas.add_uv_mesh(np.ascontiguousarray(spread, dtype=np.float32), np.ascontiguousarray(faces, dtype=np.uint32))
    po = xatlas.PackOptions()
    po.rotate_charts = False
    po.rotate_charts_to_axis = False
    po.padding = int(options.padding)
    po.resolution = int(options.resolution)
    po.bilinear = True
    atlas.generate(xatlas.ChartOptions(), po)
    vmapping, indices, packed = atlas[0]
    if len(indices) != len(faces):
        raise RuntimeError(f"xatlas returned {len(indices)} faces for {len(faces)}")
    out_uv = packed.astype(np.float64) * np.array([atlas.width, atlas.height], dtype=np.float64)
    out_uv /= float(max(atlas.width, atlas.height))
    # Per shell, fit out = c + a * (in - m) with a complex a = s e^{i theta} (rotation and scale only).
    src = spread[faces].reshape(-1, 2)
    dst = out_uv[indices].reshape(-1, 2)
    sh = np.repeat(shell_of_face, 3)
    cnt = np.maximum(np.bincount(sh, minlength=n_shells), 1)
    m_in = np.stack([np.bincount(sh, weights=src[:, k], minlength=n_shells) for k in (0, 1)], 1) / cnt[:, None]
    m_out = np.stack([np.bincount(sh, weights=dst[:, k], minlength=n_shells) for k in (0, 1)], 1) / cnt[:, None]
    zi = (src[:, 0] - m_in[sh, 0]) + 1j * (src[:, 1] - m_in[sh, 1])
    zo = (dst[:, 0] - m_out[sh, 0]) + 1j * (dst[:, 1] - m_out[sh, 1])
    num = np.bincount(sh, weights=(np.conj(zi) * zo).real, minlength=n_shells) + 1j * np.bincount(
        sh, weights=(np.conj(zi) * zo).imag, minlength=n_shells)
    den = np.bincount(sh, weights=np.abs(zi) ** 2, minlength=n_shells)
    a = np.where(den > 0, num / np.where(den > 0, den, 1.0), 1.0)
    scale = float(np.median(np.abs(a[den > 0]))) if (den > 0).any() else 1.0
    rot = np.exp(1j * np.angle(a))
    zv = (spread[:, 0] - m_in[shell_of_vertex, 0]) + 1j * (spread[:, 1] - m_in[shell_of_vertex, 1])
    zv = zv * rot[shell_of_vertex] * scale
    placed = np.stack([zv.real, zv.imag], 1) + m_out[shell_of_vertex]
    # Keep inside the unit square (a fit residual can poke out by a hair).
    lo, hi = placed.min(0), placed.max(0)
    ext = float(max((hi - lo).max(), 1e-300))
    if lo.min() < 0 or hi.max() > 1:
        placed = (placed - np.minimum(lo, 0)) / max(ext, 1.0)
    corner = placed[faces]
    a2 = corner[:, 1] - corner[:, 0]
    b2 = corner[:, 2] - corner[:, 0]
    utilization = float(np.abs(0.5 * (a2[:, 0] * b2[:, 1] - a2[:, 1] * b2[:, 0])).sum())
    return corner, utilization

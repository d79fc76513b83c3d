"""A UV map as a small PNG: every face filled in UV space and coloured by its area distortion.

Colour: ``log2`` of the face's area ratio ``r_f = a_f / A_f`` (``UnwrapResult.face_ratio``) on a diverging scale,
blue where the map shrinks a face (``r <= 1/2``), pale grey where it keeps its area, red where it grows it
(``r >= 2``); flipped faces in yellow. numpy and zlib only (no image library), so a worker renders it in
milliseconds.
"""

from __future__ import annotations

import struct
import zlib

import numpy as np

BACKGROUND = (34, 36, 40)
FLIPPED = (255, 214, 0)
_STOPS = np.array([[59, 76, 192], [221, 221, 221], [180, 4, 38]], dtype=np.float64)
_MAX_CANDIDATES = 4_000_000
"""Pixel candidates tested at once (memory bound of the rasteriser)."""


def distortion_colours(face_ratio: np.ndarray, flipped: np.ndarray | None = None) -> np.ndarray:
    """``(F, 3)`` uint8 colour of each face: ``log2(face_ratio)`` clipped to [-1, 1] on blue - grey - red."""
    ratio = np.asarray(face_ratio, dtype=np.float64)
    with np.errstate(divide="ignore", invalid="ignore"):
        t = np.clip(np.log2(ratio), -1.0, 1.0)
    t = np.where(np.isfinite(t), t, 0.0)
    low = t < 0
    a = np.where(low[:, None], _STOPS[0], _STOPS[1])
    b = np.where(low[:, None], _STOPS[1], _STOPS[2])
    s = np.where(low, t + 1.0, t)[:, None]
    colours = np.rint(a + (b - a) * s).astype(np.uint8)
    if flipped is not None:
        colours[np.asarray(flipped, dtype=bool)] = FLIPPED
    return colours


def rasterize(corner_uvs: np.ndarray, colours: np.ndarray, size: int = 256) -> np.ndarray:
    """``(size, size, 3)`` uint8 image of the triangles ``corner_uvs`` ``(F, 3, 2)`` (UV square [0, 1]^2, v up)
    filled with ``colours`` ``(F, 3)``; a face too small to cover a pixel centre still marks its centroid's
    pixel."""
    img = np.empty((size, size, 3), dtype=np.uint8)
    img[:] = BACKGROUND
    uv = np.asarray(corner_uvs, dtype=np.float64)
    ok = np.isfinite(uv).all(axis=(1, 2))
    uv, colours = uv[ok], np.asarray(colours)[ok]
    if not len(uv):
        return img
    p = uv * size - 0.5  # pixel-centre coordinates: pixel i has its centre at i
    p[..., 1] = size - 1 - p[..., 1]
    centre = np.clip(np.rint(p.mean(axis=1)).astype(np.int64), 0, size - 1)
    img[centre[:, 1], centre[:, 0]] = colours
    lo = np.clip(np.ceil(p.min(axis=1)), 0, size).astype(np.int64)
    hi = np.clip(np.floor(p.max(axis=1)), -1, size - 1).astype(np.int64)
    span = np.maximum(hi - lo + 1, 0)
    count = span[:, 0] * span[:, 1]
    start = 0
    while start < len(count):
        stop = start + max(1, int(np.searchsorted(np.cumsum(count[start:]), _MAX_CANDIDATES)))
        _fill(img, p[start:stop], lo[start:stop], span[start:stop], count[start:stop], colours[start:stop])
        start = stop
    return img


def _fill(img, p, lo, span, count, colours) -> None:
    """Colour the pixel centres inside each triangle of ``p`` among its bounding box's (``lo``, ``span``)."""
    total = int(count.sum())
    if total == 0:
        return
    # Edge functions e = a x + b y + c per face and edge, signed so that the inside is e >= 0.
    u, v = p, np.roll(p, -1, axis=1)
    a = u[..., 1] - v[..., 1]
    b = v[..., 0] - u[..., 0]
    c = -a * u[..., 0] - b * u[..., 1]
    d1, d2 = p[:, 1] - p[:, 0], p[:, 2] - p[:, 0]
    orient = np.where(d1[:, 0] * d2[:, 1] - d1[:, 1] * d2[:, 0] < 0, -1.0, 1.0)[:, None]
    a, b, c = (np.ascontiguousarray((z * orient).T, dtype=np.float32) for z in (a, b, c))  # (3 edges, F)
    face = np.repeat(np.arange(len(p)), count)
    k = np.arange(total) - np.repeat(np.cumsum(count) - count, count)
    width = span[face, 0]
    x = lo[face, 0] + k % width
    y = lo[face, 1] + k // width
    xf, yf = x.astype(np.float32), y.astype(np.float32)
    inside = np.ones(total, dtype=bool)
    for j in range(3):  # one edge at a time over contiguous float32 arrays: several times faster than (N, 3)
        inside &= a[j][face] * xf + b[j][face] * yf + c[j][face] >= -1e-6
    img[y[inside], x[inside]] = colours[face[inside]]


def png_bytes(img: np.ndarray) -> bytes:
    """An 8-bit RGB PNG of ``img`` ``(H, W, 3)`` uint8."""
    img = np.ascontiguousarray(img, dtype=np.uint8)
    h, w = img.shape[:2]
    raw = np.concatenate([np.zeros((h, 1), dtype=np.uint8), img.reshape(h, w * 3)], axis=1).tobytes()

    def chunk(kind: bytes, data: bytes) -> bytes:
        return struct.pack(">I", len(data)) + kind + data + struct.pack(">I", zlib.crc32(kind + data) & 0xFFFFFFFF)

    return (b"\x89PNG\r\n\x1a\n" + chunk(b"IHDR", struct.pack(">IIBBBBB", w, h, 8, 2, 0, 0, 0))
            + chunk(b"IDAT", zlib.compress(raw, 6)) + chunk(b"IEND", b""))


def uv_thumbnail(unwrap_result, size: int = 256) -> bytes:
    """The PNG of an :class:`~core.uv.unwrap.UnwrapResult`, faces coloured by area distortion."""
    colours = distortion_colours(unwrap_result.face_ratio, unwrap_result.flipped)
    return png_bytes(rasterize(unwrap_result.corner_uvs, colours, size))

"""Framing a mesh in the 3D view, as plain numpy (no Qt, no VTK): its up axis, a front view and a camera distance
that makes it fill the view.

The up axis is read from the mesh itself: the coordinate axis of the longest bounding-box extent (a standing
character, a tree, a building is taller than it is wide or deep). MakeHuman and glTF assets are Y-up, Blender and
many DCC exports Z-up; extents within a few percent of each other are decided by that convention (Y, then Z, then
X). The camera looks at the widest side of the other two, so a character is seen from the front (or the back: a mesh
does not say which way it faces; the sign follows the right-handed convention of both tools, +Z for Y-up, -Y for
Z-up).
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

AXIS_NAMES = ("X", "Y", "Z")
UP_PREFERENCE = (1, 2, 0)
"""Axes in the order a tie between extents is decided: Y-up, then Z-up, then X-up."""
TIE = 0.05
"""Extents within this fraction of the longest count as equally long."""
FILL = 0.92
"""Fraction of the view's height (or width, whichever binds) the mesh fills after a reset."""


def up_axis(points: np.ndarray, tie: float = TIE) -> int:
    """Index (0 X, 1 Y, 2 Z) of the axis that points up for ``points (N, 3)``: the longest bounding-box extent,
    ties (within ``tie`` of the longest) decided Y, then Z, then X; 1 (Y) for an empty or degenerate set."""
    points = np.asarray(points, dtype=np.float64).reshape(-1, 3)
    if len(points) == 0:
        return 1
    extent = np.ptp(points, axis=0)
    longest = float(extent.max())
    if not np.isfinite(longest) or longest <= 0:
        return 1
    return next(axis for axis in UP_PREFERENCE if extent[axis] >= (1.0 - tie) * longest)


@dataclass(frozen=True)
class Frame:
    """A front view: the camera at ``center + distance * toward`` looking at ``center`` with ``up`` up on screen."""

    center: np.ndarray
    up: np.ndarray
    right: np.ndarray
    toward: np.ndarray
    distance: float

    @property
    def position(self) -> np.ndarray:
        return self.center + self.distance * self.toward


def front_axes(points: np.ndarray) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """``(up, right, toward)`` unit vectors: ``up`` the detected up axis, ``right`` the wider of the other two
    axes (X on a tie), ``toward`` (from the mesh to the camera) ``right x up``: +Z for a Y-up mesh, -Y for Z-up."""
    points = np.asarray(points, dtype=np.float64).reshape(-1, 3)
    up_index = up_axis(points)
    extent = np.ptp(points, axis=0) if len(points) else np.zeros(3)
    a, b = (axis for axis in range(3) if axis != up_index)
    right_index = a if extent[a] >= (1.0 - TIE) * extent[b] else b
    up, right = np.eye(3)[up_index], np.eye(3)[right_index]
    return up, right, np.cross(right, up)


def fit_distance(points: np.ndarray, center: np.ndarray, right: np.ndarray, up: np.ndarray, toward: np.ndarray,
                 view_angle: float = 30.0, aspect: float = 1.0, fill: float = FILL) -> float:
    """Camera distance from ``center`` along ``toward`` at which every point lies inside ``fill`` of a perspective
    view of vertical angle ``view_angle`` (degrees) and width / height ``aspect``."""
    rel = np.asarray(points, dtype=np.float64).reshape(-1, 3) - center
    if len(rel) == 0:
        return 1.0
    half = np.tan(np.radians(view_angle) / 2.0) * fill
    across = np.maximum(np.abs(rel @ up) / half, np.abs(rel @ right) / (half * max(aspect, 1e-6)))
    depth = rel @ toward
    distance = float(np.max(depth + across))
    return max(distance, float(depth.max()) * 1.01, 1e-6)


def front_frame(points: np.ndarray, view_angle: float = 30.0, aspect: float = 1.0, fill: float = FILL) -> Frame:
    """The front view of ``points`` that fills ``fill`` of the view (see :func:`front_axes`, :func:`fit_distance`)."""
    points = np.asarray(points, dtype=np.float64).reshape(-1, 3)
    up, right, toward = front_axes(points)
    center = (points.min(0) + points.max(0)) / 2.0 if len(points) else np.zeros(3)
    return Frame(center, up, right, toward, fit_distance(points, center, right, up, toward, view_angle, aspect, fill))

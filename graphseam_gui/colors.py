"""Colour maps of the views, as plain numpy (no Qt): face colours by shell, UV distortion colours, and the legend
entries that name every colour the two views draw."""

from __future__ import annotations

import numpy as np

BASE_RGB = np.array([200, 200, 205], dtype=np.uint8)
HIGHLIGHT_RGB = np.array([255, 196, 0], dtype=np.uint8)
FLIP_RGB = np.array([255, 0, 255], dtype=np.uint8)

PROBABILITY_CMAP = ["#c8c8cd", "#9ecae1", "#4292c6", "#08519c", "#08306b"]
"""Edge colours by seam probability: 0 blends into the grey surface, 1 is dark blue (seams themselves are red)."""
SEAM_RGB = np.array([220, 20, 61], dtype=np.uint8)
CUT_RGB = np.array([40, 210, 90], dtype=np.uint8)
"""The unwrap's added cuts (closing, relief, distortion paths) beyond the seams: green, unlike any other colour."""
CANDIDATE_MIN = 0.1
"""With the wireframe off, only edges at least this likely to be seams are drawn (coloured by probability)."""

UV_COMPRESSED = "compressed"
UV_STRETCHED = "stretched"
TEACH_RGB = np.array([0, 230, 230], dtype=np.uint8)
"""The teaching region the artist stepped to (Model confidence > Next): cyan."""
LEGEND_3D = (("seams", SEAM_RGB, "rectangle"), ("added cuts", CUT_RGB, "rectangle"),
             ("likely seams: P(seam)", PROBABILITY_CMAP[2], "rectangle"),
             ("selected shell", HIGHLIGHT_RGB, "rectangle"), ("region to check", TEACH_RGB, "rectangle"))
"""``(text, colour, face)`` of every colour of the 3D view (the surface grey and shell colours aside)."""
LEGEND_UV = (("selected shell", HIGHLIGHT_RGB, "rectangle"), ("flipped faces", FLIP_RGB, "rectangle"))
"""The UV view's colours beside its distortion bar (blue: compressed, white: none, red: stretched)."""

# A qualitative palette for shells (light enough that seam lines stay visible over it).
SHELL_PALETTE = np.array([
    [141, 211, 199], [255, 255, 179], [190, 186, 218], [251, 128, 114], [128, 177, 211], [253, 180, 98],
    [179, 222, 105], [252, 205, 229], [217, 217, 217], [188, 128, 189], [204, 235, 197], [255, 237, 111],
], dtype=np.uint8)


def face_colors(n_faces: int, shell_of_face: np.ndarray | None, selected_shell: int, show_shells: bool) -> np.ndarray:
    """``(F, 3)`` uint8: grey, or a palette colour per shell; the selected shell highlighted."""
    if show_shells and shell_of_face is not None:
        out = SHELL_PALETTE[np.asarray(shell_of_face) % len(SHELL_PALETTE)]
    else:
        out = np.broadcast_to(BASE_RGB, (n_faces, 3)).copy()
    if selected_shell >= 0 and shell_of_face is not None:
        out[np.asarray(shell_of_face) == selected_shell] = HIGHLIGHT_RGB
    return out


def log2_ratio(face_ratio: np.ndarray) -> np.ndarray:
    """``log2(r_f)`` ``(F,)``: 0 for no area distortion, -1 for half the area (compressed), +1 for double."""
    r = np.asarray(face_ratio, dtype=np.float64)
    with np.errstate(divide="ignore", invalid="ignore"):
        out = np.log2(np.where(r > 0, r, np.nan))
    return np.nan_to_num(out, nan=0.0, posinf=0.0, neginf=0.0)


def symmetric_range(values: np.ndarray, floor: float = 0.25, quantile: float = 0.95) -> float:
    """Half-width of a colour range centred on 0 covering ``quantile`` of ``|values|`` (at least ``floor``)."""
    if len(values) == 0:
        return floor
    return float(max(np.quantile(np.abs(values), quantile), floor))


def space_bar_title(plotter, title: str, pixels: int = 10) -> None:
    """Lift a vertical colour bar's title off the bar, so its top label does not overlap it (VTK's default: 0 px)."""
    bars = getattr(plotter, "scalar_bars", None)
    if bars is not None and title in bars.keys():
        bars[title].SetVerticalTitleSeparation(pixels)


def bar_args(title: str, fmt: str, position_y: float = 0.3, height: float = 0.4) -> dict:
    """pyvista ``scalar_bar_args``: a short vertical bar at the left edge of a view (its title on top)."""
    return {"title": title, "vertical": True, "position_x": 0.03, "position_y": position_y, "width": 0.07,
            "height": height, "title_font_size": 14, "label_font_size": 12, "n_labels": 5, "fmt": fmt,
            "color": "white"}


def add_legend(plotter, entries, size: tuple[float, float], border: float = 0.02):
    """A legend of ``entries`` (``LEGEND_3D`` / ``LEGEND_UV``) in the upper right corner of ``plotter``'s view,
    ``size`` (width, height) in viewport fractions, on a translucent dark box; returns the vtkLegendBoxActor.
    (Placed here: pyvista's ``loc`` takes the legend's height for its width.)"""
    legend = plotter.add_legend(legend_labels(entries), bcolor="#1e1f22", loc=None, name="legend",
                                background_opacity=0.75)
    legend.GetPositionCoordinate().SetValue(1.0 - size[0] - border, 1.0 - size[1] - border)
    legend.GetPosition2Coordinate().SetValue(size[0], size[1])
    legend.SetPadding(4)
    return legend


def legend_labels(entries) -> list[list]:
    """pyvista ``add_legend`` labels ``[[text, (r, g, b) in 0..1, face], ...]`` of ``LEGEND_3D`` / ``LEGEND_UV``."""
    out = []
    for text, colour, face in entries:
        rgb = colour if isinstance(colour, str) else tuple(float(c) / 255.0 for c in colour)
        out.append([text, rgb, face])
    return out

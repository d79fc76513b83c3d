"""The UV view: packed shells in the unit square, faces coloured by log2 of the area ratio r_f.

Diverging map (compression blue, stretch red, white at r_f = 1) over a symmetric range, the colour bar's ends
labelled "compressed" and "stretched"; flipped faces drawn in magenta, the selected shell outlined in yellow, both
named in a legend. A click selects the shell under the cursor (the same selection as the 3D view).
"""

from __future__ import annotations

import numpy as np
import pyvista as pv
from PySide6 import QtCore

from .colors import (FLIP_RGB, HIGHLIGHT_RGB, LEGEND_UV, UV_COMPRESSED, UV_STRETCHED, add_legend, bar_args,
                     log2_ratio, space_bar_title, symmetric_range)
from .plot_view import PlotView

CLICK_SLOP_PX = 4
UV_BAR_TITLE = "log2 r_f"
BAR_END_LABELS = ((UV_STRETCHED, "#f4a582", 0.725, "bottom"), (UV_COMPRESSED, "#92c5de", 0.29, "top"))
"""``(text, colour, y, vertical justification)`` of the words at the distortion bar's ends (viewport y: the bar of
``colors.bar_args`` spans 0.3 to 0.7 with its title on top)."""
BAR_END_FONT_PX = 14


def uv_polydata(corner_uvs: np.ndarray) -> pv.PolyData:
    """One triangle per face with its own three corner points ``(F*3, 3)``, z = 0; cell f is face f."""
    n = len(corner_uvs)
    points = np.zeros((n * 3, 3))
    points[:, :2] = corner_uvs.reshape(-1, 2)
    cells = np.column_stack([np.full(n, 3), np.arange(n * 3).reshape(n, 3)]).ravel()
    return pv.PolyData(points, cells)


class UVView(PlotView):
    def __init__(self, document, parent=None):
        super().__init__(document, background="#1e1f22", pick_tolerance=0.0, parent=parent)
        self.plotter.enable_image_style()  # pan and zoom, no rotation
        self.plotter.enable_parallel_projection()
        self.poly = None
        self.actor = None
        self.legend = None
        self.bar_labels: dict = {}  # "compressed" / "stretched" -> the vtkTextActor at that end of the bar
        self._framed = False  # the current mesh's first map reset the view
        document.mesh_changed.connect(self.on_mesh)
        document.unwrap_changed.connect(self.on_unwrap)
        document.selection_changed.connect(lambda _s: self.on_selection())
        document.seams_changed.connect(self.on_selection)

    def on_mesh(self) -> None:
        """A new mesh: no map until its first one arrives. The unit square, the legend, the map's actor and its
        colour bar are made once and kept (adding them makes pyvista render each time); the map, its bar and the
        bar's end labels are hidden until then, the flips and the selection outline removed."""
        if self.legend is None:
            square = pv.PolyData(np.array([[0, 0, 0], [1, 0, 0], [1, 1, 0], [0, 1, 0.0]]),
                                 lines=np.array([5, 0, 1, 2, 3, 0]))
            self.plotter.add_mesh(square, color="#6b6f76", line_width=1, name="unit-square", pickable=False,
                                  render=False)
            self.legend = add_legend(self.plotter, LEGEND_UV, (0.32, 0.06))
        self._show_map(False)
        for name in ("flips", "selection"):
            self.plotter.remove_actor(name, reset_camera=False, render=False)
        self._framed = False
        self.request_render()

    def _show_map(self, visible: bool) -> None:
        for actor in [self.actor, *self.bar_labels.values(), *getattr(self.plotter, "scalar_bars", {}).values()]:
            if actor is not None:
                actor.SetVisibility(visible)

    def _label_bar_ends(self) -> None:
        """Name the distortion bar's ends (shown with the first map of a mesh; the bar's range follows each map)."""
        if self.bar_labels:
            return
        for text, colour, y, justify in BAR_END_LABELS:
            actor = self.plotter.add_text(text, position=(0.03, y), viewport=True, color=colour, name=f"bar-{text}",
                                          render=False)
            prop = actor.GetTextProperty()
            prop.SetFontSize(BAR_END_FONT_PX)
            prop.SetVerticalJustification(2 if justify == "top" else 0)  # VTK_TEXT_TOP / VTK_TEXT_BOTTOM
            self.bar_labels[text] = actor

    def on_unwrap(self) -> None:
        result = self.doc.unwrap_result
        if result is None:
            return
        values = log2_ratio(result.face_ratio)
        limit = symmetric_range(values)
        poly = uv_polydata(np.asarray(result.corner_uvs))
        poly.cell_data["log2 area ratio"] = values.astype(np.float32)
        if self.actor is None:
            self.poly = poly
            self.actor = self.plotter.add_mesh(
                poly, scalars="log2 area ratio", cmap="coolwarm", clim=(-limit, limit), name="uv",
                reset_camera=False, render=False, pickable=True, scalar_bar_args=bar_args(UV_BAR_TITLE, "%.2f"))
            space_bar_title(self.plotter, UV_BAR_TITLE)
            self._label_bar_ends()
            self.picker.InitializePickList()
            self.picker.AddPickList(self.actor)
        else:
            self.poly.copy_from(poly)  # the same actor shows the new map
        self.actor.mapper.scalar_range = (-limit, limit)  # this map's own range, on the actor and its bar
        self.plotter.update_scalar_bar_range((-limit, limit), name=UV_BAR_TITLE)
        self._show_map(True)
        flipped = np.flatnonzero(np.asarray(result.flipped))
        if len(flipped):
            self.plotter.add_mesh(uv_polydata(np.asarray(result.corner_uvs)[flipped]), color=FLIP_RGB / 255.0,
                                  name="flips", reset_camera=False, render=False, pickable=False)
        else:
            self.plotter.remove_actor("flips", reset_camera=False, render=False)
        self.on_selection(render=False)
        if not self._framed:
            self._framed = True
            self.reset_view()
        self.render_now()  # the live result: render before the panels repaint (see PlotView)

    def on_selection(self, render: bool = True) -> None:
        result = self.doc.unwrap_result
        shell = self.doc.selected_shell
        shell_of_face = self.doc.shell_of_face
        if result is None or shell < 0 or shell_of_face is None or len(result.corner_uvs) != len(shell_of_face):
            if "selection" not in self.plotter.actors:
                return  # nothing shown, nothing to clear: no render (seams change on every slider move)
            self.plotter.remove_actor("selection", reset_camera=False, render=False)
        else:
            faces = np.flatnonzero(shell_of_face == shell)
            outline = uv_polydata(np.asarray(result.corner_uvs)[faces]).extract_feature_edges(
                boundary_edges=True, feature_edges=False, manifold_edges=False, non_manifold_edges=False)
            if outline.n_points == 0:
                outline = uv_polydata(np.asarray(result.corner_uvs)[faces])
            self.plotter.add_mesh(outline, color=HIGHLIGHT_RGB / 255.0, line_width=3, name="selection",
                                  reset_camera=False, render=False, pickable=False)
        if render:
            self.request_render()

    def reset_view(self) -> None:
        self.plotter.view_xy(render=False)
        self.plotter.renderer.reset_camera(render=False)  # the plotter's reset_camera renders whatever it is told
        self.request_render()

    def pick_face(self, x: float, y: float) -> int:
        if self.actor is None or self.doc.unwrap_result is None:
            return -1
        ratio = self.plotter.interactor.devicePixelRatioF()
        height = self.plotter.interactor.height()
        if not self.picker.Pick(x * ratio, (height - y) * ratio, 0, self.plotter.renderer):
            return -1
        return int(self.picker.GetCellId())

    def click(self, x: float, y: float) -> None:
        face = self.pick_face(x, y)
        if face < 0:
            self.doc.select_shell(-1)
        else:
            self.doc.select_shell_of_face(face)  # shells are numbered as in the document (both views agree)

    def eventFilter(self, obj, event) -> bool:
        kind = event.type()
        if kind == QtCore.QEvent.MouseButtonPress and event.button() == QtCore.Qt.LeftButton:
            self._press_pos = event.position()
        elif kind == QtCore.QEvent.MouseButtonRelease and event.button() == QtCore.Qt.LeftButton:
            if self._press_pos is not None and (event.position() - self._press_pos).manhattanLength() <= CLICK_SLOP_PX:
                self.click(event.position().x(), event.position().y())
            self._press_pos = None
        return False

    def close(self) -> bool:
        self.plotter.close()
        return super().close()

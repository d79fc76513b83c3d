"""The 3D view: shaded mesh, likely seams coloured by seam probability, current seams as thick lines, the unwrap's
added cuts, a legend, picking.

The edge line actor holds one line cell per canonical edge, in order, so a picked cell id is an edge id
(:func:`cell_to_edge` is the one conversion). It is the wireframe: hidden by default (at 10k faces every edge drawn
is a grey mesh over the body), shown by View > Show wireframe (:meth:`MeshView.set_wireframe`); without it only the
edges with ``P(seam) >= CANDIDATE_MIN`` are drawn, in the same colours, and a pick on the surface takes the face's
nearest edge. A new mesh (and View > Reset view) is framed upright from the front, filling the view
(:mod:`graphseam_gui.framing`). Clicking without dragging in the view tool selects a shell; in the edit tools the left
button edits instead of orbiting.
"""

from __future__ import annotations

import numpy as np
import pyvista as pv
from matplotlib.colors import LinearSegmentedColormap
from PySide6 import QtCore

from core.seams.edits import nearest_vertex

from . import framing
from .colors import (CANDIDATE_MIN, CUT_RGB, LEGEND_3D, PROBABILITY_CMAP, SEAM_RGB, TEACH_RGB, add_legend,
                     bar_args, face_colors, space_bar_title)
from .plot_view import PlotView

SEAM_COLOR = tuple(SEAM_RGB / 255.0)
CUT_COLOR = tuple(CUT_RGB / 255.0)
TEACH_COLOR = tuple(TEACH_RGB / 255.0)
NO_LINES = np.zeros(0, dtype=np.int64)
PATH_COLOR = (1.0, 0.55, 0.0)
CLICK_SLOP_PX = 4
PROBABILITY_COLORMAP = LinearSegmentedColormap.from_list("seam probability", PROBABILITY_CMAP)
LEGEND_SIZE = (0.3, 0.15)
BAR_Y, BAR_HEIGHT = 0.04, 0.3
"""The P(seam) bar in the lower left corner, clear of a standing character's hands (the legend is upper right)."""


def cell_to_edge(cell_id: int, n_edges: int) -> int:
    """Canonical edge id of a picked cell of the edge line actor (cell i is edge i); -1 when out of range."""
    return int(cell_id) if 0 <= cell_id < n_edges else -1


def lines_cells(edges: np.ndarray) -> np.ndarray:
    """VTK line connectivity ``[2, a, b, 2, c, d, ...]`` for ``edges (K, 2)``."""
    out = np.empty((len(edges), 3), dtype=np.int64)
    out[:, 0] = 2
    out[:, 1:] = edges
    return out.ravel()


class MeshView(PlotView):
    def __init__(self, document, tools, parent=None):
        super().__init__(document, background="#2b2d31", pick_tolerance=0.004, parent=parent)
        # one light from the camera (Maya's default lighting) instead of pyvista's five-light kit: every side the
        # artist turns to is lit, and a render costs 23 ms instead of 29 on a software OpenGL (10k-face body)
        self.plotter.renderer.remove_all_lights()
        self.plotter.add_light(pv.Light(light_type="headlight"))
        self.tools = tools  # a ToolController: what the left button does
        self.surface = self.edges_poly = self.seams_poly = self.candidates_poly = self.cuts_poly = None
        self.surface_actor = self.edges_actor = self.seams_actor = self.marker_actor = None
        self.candidates_actor = self.cuts_actor = self.legend = None
        self.teach_poly = None  # the teaching region stepped to (Model confidence), drawn over everything
        self.wireframe = False  # View > Show wireframe: every edge, not only the likely seams
        self.frame: framing.Frame | None = None  # the last reset's framing
        self._cut_edges = np.zeros(0, dtype=np.int64)
        self._path_start = -1
        document.mesh_changed.connect(self.on_mesh)
        document.probabilities_changed.connect(self.on_probabilities)
        document.seams_changed.connect(self.on_seams)
        document.unwrap_changed.connect(self.on_unwrap)
        document.selection_changed.connect(lambda _s: self.on_faces())
        document.teach_changed.connect(self.on_teach)
        tools.tool_changed.connect(self.on_faces)

    # --- drawing -----------------------------------------------------------------------------------------------

    def on_mesh(self) -> None:
        """Show the document's new mesh: the first mesh builds the scene (actors, colour bar, legend, pick list);
        later ones replace the actors' data in place, which renders nothing until the seams arrive (adding actors,
        a legend or a bar makes pyvista render each time, 25 ms apiece on a software OpenGL)."""
        mesh = self.doc.mesh
        polys = _scene_data(mesh)
        if self.surface is None:
            self._build_scene(*polys)
        else:
            for mine, new in zip((self.surface, self.edges_poly, self.candidates_poly, self.cuts_poly,
                                  self.seams_poly), polys):
                mine.copy_from(new)
            self.plotter.remove_actor("path-start", reset_camera=False, render=False)
            self.teach_poly.copy_from(pv.PolyData(mesh.vertices, lines=NO_LINES))
        self._cut_edges = np.zeros(0, dtype=np.int64)
        self._path_start = -1
        self.reset_view()
        self.on_probabilities()  # the seams follow at once (Document.set_mesh emits seams_changed): they render

    def _build_scene(self, surface, edges, candidates, cuts, seams) -> None:
        p = self.plotter
        self.surface, self.edges_poly, self.candidates_poly, self.cuts_poly, self.seams_poly = (
            surface, edges, candidates, cuts, seams)
        self.surface_actor = p.add_mesh(surface, scalars="rgb", rgb=True, show_edges=False,
                                        smooth_shading=False, name="surface", reset_camera=False, render=False,
                                        pickable=True)
        self.surface_actor.prop.interpolation = "gouraud"  # smooth shading over the same points and cells
        self.edges_actor = p.add_mesh(edges, scalars="seam probability", cmap=PROBABILITY_COLORMAP, clim=(0, 1),
                                      line_width=1.5, name="edges", reset_camera=False, render=False,
                                      scalar_bar_args=bar_args("P(seam)", "%.1f", BAR_Y, BAR_HEIGHT))
        space_bar_title(p, "P(seam)")
        self.candidates_actor = p.add_mesh(candidates, scalars="seam probability", clim=(0, 1),
                                           cmap=PROBABILITY_COLORMAP, line_width=2.5, name="candidates",
                                           reset_camera=False, render=False, pickable=False,
                                           show_scalar_bar=False)
        self.cuts_actor = p.add_mesh(cuts, color=CUT_COLOR, line_width=4, name="cuts", reset_camera=False,
                                     render=False, pickable=False)
        self.seams_actor = p.add_mesh(seams, color=SEAM_COLOR, line_width=5, name="seams", reset_camera=False,
                                      render=False, render_lines_as_tubes=False)
        self.teach_poly = pv.PolyData(surface.points, lines=NO_LINES)
        p.add_mesh(self.teach_poly, color=TEACH_COLOR, line_width=7, name="teach", reset_camera=False, render=False,
                   pickable=False)
        self.legend = add_legend(p, LEGEND_3D, LEGEND_SIZE)
        self.picker.InitializePickList()
        self.picker.AddPickList(self.edges_actor)
        self.picker.AddPickList(self.surface_actor)

    def on_probabilities(self) -> None:
        if self.edges_poly is None:
            return
        probs = self.doc.probabilities
        values = np.zeros(self.doc.mesh.n_edges, np.float32) if probs is None else probs
        self.edges_poly.cell_data["seam probability"][:] = values
        self.edges_poly.Modified()
        likely = np.flatnonzero(values >= CANDIDATE_MIN)
        poly = pv.PolyData(self.doc.mesh.vertices, lines=lines_cells(self.doc.mesh.edges[likely]) if len(likely)
                           else NO_LINES)
        poly.cell_data["seam probability"] = np.asarray(values[likely], dtype=np.float32)
        self.candidates_poly.copy_from(poly)
        self._show_edges(probs is not None)
        self.request_render()

    def _show_edges(self, have_probabilities: bool) -> None:
        """The wireframe (every edge) or only the likely seams; the P(seam) bar whenever there are probabilities."""
        self.edges_actor.SetVisibility(self.wireframe)
        self.candidates_actor.SetVisibility(have_probabilities and not self.wireframe)
        for bar in getattr(self.plotter, "scalar_bars", {}).values():
            bar.SetVisibility(have_probabilities)

    def set_wireframe(self, on: bool) -> None:
        """View > Show wireframe: draw every mesh edge (coloured by probability) instead of only the likely seams."""
        self.wireframe = bool(on)
        if self.edges_actor is not None:
            self._show_edges(self.doc.probabilities is not None)
            self.request_render()

    def on_unwrap(self) -> None:
        """Draw the added cuts of the shown UV map (edges the unwrap cut beyond the seams)."""
        result = self.doc.unwrap_result
        if self.cuts_poly is None or result is None:
            return
        cuts = np.asarray(getattr(result, "added_cut_edges", NO_LINES), dtype=np.int64)
        if np.array_equal(cuts, self._cut_edges):
            return  # the same cuts (the usual case): no render
        self._cut_edges = cuts
        self.cuts_poly.lines = lines_cells(self.doc.mesh.edges[cuts]) if len(cuts) else NO_LINES
        self.cuts_poly.Modified()
        self.request_render()

    def on_seams(self) -> None:
        if self.seams_poly is None or self.doc.seams is None:
            return
        seam_edges = self.doc.mesh.edges[self.doc.seams]
        self.seams_poly.lines = lines_cells(seam_edges) if len(seam_edges) else NO_LINES
        self.seams_poly.Modified()
        self.on_faces()
        self.render_now()  # new seams are the live result: render before the panels repaint (see PlotView)

    def on_faces(self) -> None:
        if self.surface is None:
            return
        doc = self.doc
        self.surface.cell_data["rgb"][:] = face_colors(doc.mesh.n_faces, doc.shell_of_face, doc.selected_shell,
                                                       self.tools.show_shells)
        self.surface.Modified()
        self.request_render()

    def on_teach(self, index: int) -> None:
        """Draw the teaching region ``index`` (none for -1) and frame it, seen from outside the surface."""
        if self.teach_poly is None or self.doc.mesh is None:
            return
        regions = self.doc.teaching_regions
        if not 0 <= index < len(regions):
            if self.teach_poly.n_lines:
                self.teach_poly.lines = NO_LINES
                self.teach_poly.Modified()
                self.request_render()
            return
        region = regions[index]
        self.teach_poly.lines = lines_cells(self.doc.mesh.edges[region.edges])
        self.teach_poly.Modified()
        camera = self.plotter.camera
        position, focal = np.array(camera.GetPosition()), np.array(camera.GetFocalPoint())
        facing = region.normal if np.linalg.norm(region.normal) > 0 else position - focal
        facing = facing / max(np.linalg.norm(facing), 1e-12)
        size = float(np.linalg.norm(np.ptp(self.doc.mesh.vertices, axis=0)))
        reach = max(1.5 * region.radius, 0.06 * size) / np.sin(np.radians(camera.GetViewAngle()) / 2)
        up = np.array(self.frame.up if self.frame is not None else camera.GetViewUp(), dtype=np.float64)
        if abs(float(up @ facing)) > 0.95:
            up = np.array(camera.GetViewUp(), dtype=np.float64)
        self.plotter.camera_position = [tuple(region.center + reach * facing), tuple(region.center), tuple(up)]
        self.request_render()

    def reset_view(self) -> None:
        """Frame the mesh upright (its detected up axis up on screen), seen from the front, filling the view."""
        if self.doc.mesh is None:
            self.plotter.view_isometric(render=False)
            self.plotter.renderer.reset_camera(render=False)
            self.request_render()
            return
        width, height = self.plotter.renderer.GetSize()
        camera = self.plotter.camera
        self.frame = framing.front_frame(self.doc.mesh.vertices, camera.GetViewAngle(),
                                         width / height if width > 0 and height > 0 else 1.0)
        frame = self.frame
        self.plotter.camera_position = [tuple(frame.position), tuple(frame.center), tuple(frame.up)]
        self.request_render()

    # --- picking -----------------------------------------------------------------------------------------------

    def pick(self, x: float, y: float):
        """Pick at widget pixel ``(x, y)``. Returns ``(edge, face, point)``; -1 / None where nothing was hit.

        A hit on the edge line actor gives its edge directly; a hit on the surface gives the face and the face's
        edge nearest to the hit point.
        """
        if self.surface is None:
            return -1, -1, None
        ratio = self.plotter.interactor.devicePixelRatioF()
        height = self.plotter.interactor.height()
        ok = self.picker.Pick(x * ratio, (height - y) * ratio, 0, self.plotter.renderer)
        if not ok or self.picker.GetCellId() < 0:
            return -1, -1, None
        point = np.array(self.picker.GetPickPosition())
        actor = self.picker.GetActor()
        mesh = self.doc.mesh
        if actor is self.edges_actor:
            edge = cell_to_edge(self.picker.GetCellId(), mesh.n_edges)
            face = int(mesh.topology.edge_faces[edge, 0]) if edge >= 0 else -1
            return edge, face, point
        face = int(self.picker.GetCellId())
        candidates = mesh.topology.face_edges[face]
        ends = mesh.vertices[mesh.edges[candidates]]
        return int(candidates[np.argmin(_point_segment_distance(point, ends[:, 0], ends[:, 1]))]), face, point

    def pick_vertex(self, x: float, y: float) -> int:
        _edge, face, point = self.pick(x, y)
        return -1 if face < 0 else nearest_vertex(self.doc.mesh, point, face)

    def click(self, x: float, y: float) -> None:
        """What a left click (no drag) does with the current tool."""
        doc = self.doc
        tool = self.tools.tool
        if tool == "view":
            _edge, face, _p = self.pick(x, y)
            doc.select_shell(int(doc.shell_of_face[face]) if face >= 0 else -1)
        elif tool in ("add", "erase"):
            edge, _f, _p = self.pick(x, y)
            if edge >= 0:
                doc.add_edges([edge], tool == "add")
        elif tool == "path":
            vertex = self.pick_vertex(x, y)
            if vertex < 0:
                return
            if self._path_start < 0:
                self._path_start = vertex
                self._show_marker(vertex)
            else:
                doc.add_path(self._path_start, vertex)
                self._path_start = vertex  # chain paths from the last picked vertex
                self._show_marker(vertex)

    def _show_marker(self, vertex: int) -> None:
        point = self.doc.mesh.vertices[vertex]
        self.marker_actor = self.plotter.add_mesh(pv.PolyData(point[None]), color=PATH_COLOR, point_size=14,
                                                  render_points_as_spheres=True, name="path-start",
                                                  reset_camera=False, render=False, pickable=False)
        self.request_render()

    def brush_at(self, x: float, y: float) -> None:
        vertex = self.pick_vertex(x, y)
        if vertex >= 0:
            tools = self.tools
            tools.stroke_dab(tools.brush_edges(vertex), tools.tool == "brush")

    def eventFilter(self, obj, event) -> bool:
        kind = event.type()
        if kind not in (QtCore.QEvent.MouseButtonPress, QtCore.QEvent.MouseButtonRelease, QtCore.QEvent.MouseMove):
            return False
        tools = self.tools
        tool = tools.tool
        pos = event.position()
        left = event.button() == QtCore.Qt.LeftButton or bool(event.buttons() & QtCore.Qt.LeftButton)
        if not left or self.doc.mesh is None:
            return False
        if tool == "view":
            if kind == QtCore.QEvent.MouseButtonPress:
                self._press_pos = pos
            elif kind == QtCore.QEvent.MouseButtonRelease and self._press_pos is not None:
                if (pos - self._press_pos).manhattanLength() <= CLICK_SLOP_PX:
                    self.click(pos.x(), pos.y())
                self._press_pos = None
            return False  # orbiting stays with VTK
        if tool in ("brush", "brush_erase"):
            if kind == QtCore.QEvent.MouseButtonPress:
                tools.begin_stroke()
                self.brush_at(pos.x(), pos.y())
            elif kind == QtCore.QEvent.MouseMove and tools.stroking:
                self.brush_at(pos.x(), pos.y())
            elif kind == QtCore.QEvent.MouseButtonRelease and tools.stroking:
                tools.end_stroke(erase=tool == "brush_erase")
            return True
        if kind == QtCore.QEvent.MouseButtonRelease:
            self.click(pos.x(), pos.y())
        return True

    def clear_path(self) -> None:
        self._path_start = -1
        self.plotter.remove_actor("path-start", render=False)
        self.request_render()

    def close(self) -> bool:
        self.plotter.close()
        return super().close()


def _scene_data(mesh) -> tuple[pv.PolyData, ...]:
    """The 3D view's data for ``mesh``: the shaded surface (per-face ``rgb``, smooth point normals), every edge
    (``seam probability`` per cell), and empty likely-seam, added-cut and seam line sets over its vertices."""
    faces = np.column_stack([np.full(mesh.n_faces, 3), mesh.faces]).ravel()
    surface = pv.PolyData(mesh.vertices, faces)
    surface.cell_data["rgb"] = face_colors(mesh.n_faces, None, -1, False)
    surface.point_data["Normals"] = surface.compute_normals(
        cell_normals=False, split_vertices=False, consistent_normals=False).point_data["Normals"]
    surface.point_data.active_normals_name = "Normals"
    edges = pv.PolyData(mesh.vertices, lines=lines_cells(mesh.edges))
    edges.cell_data["seam probability"] = np.zeros(mesh.n_edges, dtype=np.float32)
    candidates = pv.PolyData(mesh.vertices, lines=NO_LINES)
    candidates.cell_data["seam probability"] = np.zeros(0, dtype=np.float32)
    return surface, edges, candidates, pv.PolyData(mesh.vertices, lines=NO_LINES), pv.PolyData(mesh.vertices,
                                                                                               lines=NO_LINES)


def _point_segment_distance(p: np.ndarray, a: np.ndarray, b: np.ndarray) -> np.ndarray:
    ab = b - a
    t = np.clip(((p - a) * ab).sum(1) / np.maximum((ab * ab).sum(1), 1e-30), 0, 1)
    return np.linalg.norm(a + t[:, None] * ab - p, axis=1)

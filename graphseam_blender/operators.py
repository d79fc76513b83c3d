"""The operators under ``bpy.ops.graphseam`` (bpy). Each one writes the active mesh as an exchange file, runs
``graphseam blender ...`` and writes the answer into the mesh: seams as ``edge.use_seam``, UVs into the active UV
map. A failing run is one line in Blender's report."""

from __future__ import annotations

import os
import tempfile

import bpy
from bpy.props import BoolProperty, EnumProperty, FloatProperty, IntProperty, StringProperty

from . import mapping, meshdata, runner
from .protocol import GraphSeamCallError
from .settings import preferences, show_params


def cache_dir() -> str:
    """Where predict keeps seam probabilities between runs (new settings on the same mesh skip the network)."""
    return os.path.join(tempfile.gettempdir(), "graphseam-blender", "probabilities")


def _report_warnings(op, result: dict) -> None:
    for line in result.get("warnings") or []:
        op.report({"WARNING"}, line)


class _MeshOperator:
    bl_options = {"REGISTER", "UNDO"}

    @classmethod
    def poll(cls, context):
        obj = context.active_object
        return obj is not None and obj.type == "MESH"

    def fail(self, error) -> set:
        self.report({"ERROR"}, str(error))
        return {"CANCELLED"}

    def done(self, context, message: str) -> set:
        context.scene.graphseam.last_result = message
        self.report({"INFO"}, message)
        return {"FINISHED"}


def model_label(path: str) -> str:
    name = os.path.basename(os.path.normpath(path))
    return "bundled model" if name == "default" and "resources" in path else f"model {name}"


class GRAPHSEAM_OT_predict_seams(_MeshOperator, bpy.types.Operator):
    bl_idname = "graphseam.predict_seams"
    bl_label = "Predict Seams"
    bl_description = ("Mark the seams GraphSeam predicts for the active mesh (replacing its seams), with the "
                      "sidebar's settings")

    def execute(self, context):
        settings = context.scene.graphseam
        prefs = preferences(context)
        options = {"model": bpy.path.abspath(prefs.model_dir) if prefs.model_dir else None,
                   "style_set": bpy.path.abspath(prefs.style_set_dir) if prefs.style_set_dir else None,
                   "cache": cache_dir()}
        if not settings.use_model_settings:
            options.update(threshold=round(settings.threshold, 6), skeleton_distance=settings.skeleton_distance,
                           min_shell_faces=settings.min_shell_faces)
        try:
            with meshdata.object_mode(context) as obj:
                result = runner.run_action(prefs.executable, "predict", options, meshdata.mesh_document(obj))
                marked, unmatched = meshdata.set_seams(obj.data, result["seams"])
        except GraphSeamCallError as exc:
            return self.fail(exc)
        show_params(settings, result["params"])
        _report_warnings(self, result)
        known = (result.get("report") or {}).get("familiarity") or {}
        if known.get("unlike_training"):
            self.report({"WARNING"}, f"GraphSeam: this mesh is unlike the style set (confidence "
                                     f"{known['confidence']:.0%}): correct a few seams and retrain")
        if unmatched:
            self.report({"WARNING"}, f"{unmatched} predicted seam(s) are no edge of the mesh; skipped")
        p = result["params"]
        return self.done(context, f"GraphSeam: {marked} seam edges, {result['shells']} shells "
                                  f"({model_label(result['model'])}; threshold {p['threshold']:.2f}, skeleton "
                                  f"distance {p['skeleton_distance']}, min shell {p['min_shell_faces']})")


class GRAPHSEAM_OT_unwrap(_MeshOperator, bpy.types.Operator):
    bl_idname = "graphseam.unwrap"
    bl_label = "Unwrap"
    bl_description = "Write a UV map of the marked seams into the active UV map: GraphSeam's or Blender's unwrap"

    __annotations__ = {"method": EnumProperty(name="Method", default="PANEL", items=[
        ("PANEL", "As in the Sidebar", "The sidebar's choice"),
        ("GRAPHSEAM", "GraphSeam", "GraphSeam flattens and packs the shells"),
        ("BLENDER", "Blender", "Blender's own unwrap of the marked seams")])}

    def execute(self, context):
        settings = context.scene.graphseam
        method = settings.unwrap_method if self.method == "PANEL" else self.method
        try:
            with meshdata.object_mode(context) as obj:
                if method == "BLENDER":
                    return self._blender(context, obj, settings)
                result = runner.run_action(preferences(context).executable, "unwrap", {"quality": settings.quality},
                                           meshdata.mesh_document(obj))
                layer = meshdata.set_corner_uvs(obj.data, result["corner_uvs"])
        except GraphSeamCallError as exc:
            return self.fail(exc)
        _report_warnings(self, result)
        r = result["report"]
        return self.done(context, f"GraphSeam: unwrapped into {layer}: {result['shells']} shells, area distortion "
                                  f"{r['area_distortion']:.3f}, {r['flips']} flips, "
                                  f"{r['added_cut_edges']} cut edges added")

    def _blender(self, context, obj, settings) -> set:
        layer = meshdata.blender_unwrap(context, obj, settings.blender_method)
        sizes, corners = meshdata.polygon_corner_vertices(obj.data)
        count, _ = mapping.uv_islands(sizes, corners, meshdata.corner_uvs(obj.data))
        return self.done(context, f"Blender: unwrapped into {layer}: {count} islands")


class GRAPHSEAM_OT_add_to_style_set(_MeshOperator, bpy.types.Operator):
    bl_idname = "graphseam.add_to_style_set"
    bl_label = "Add to Style Set"
    bl_description = "Save the active mesh with its seams as a labelled example in the style set"
    bl_options = {"REGISTER"}

    __annotations__ = {
        "name": StringProperty(name="Name", default="", description="Entry name (empty: the sidebar's, else the "
                                                                    "object's)"),
        "replace": BoolProperty(name="Replace", default=False, description="Replace an entry of that name")}

    def execute(self, context):
        prefs = preferences(context)
        if not prefs.style_set_dir:
            return self.fail("no style set folder is set: set it in Edit > Preferences > Add-ons > GraphSeam")
        try:
            with meshdata.object_mode(context) as obj:
                doc = meshdata.mesh_document(obj)
                name = self.name or context.scene.graphseam.entry_name or obj.name
                result = runner.run_action(prefs.executable, "add", {
                    "style_set": bpy.path.abspath(prefs.style_set_dir), "name": name, "replace": self.replace}, doc)
        except GraphSeamCallError as exc:
            return self.fail(exc)
        _report_warnings(self, result)
        entry = result["entry"]
        if not entry["seam_edges"]:
            self.report({"WARNING"}, "the mesh has no seams marked: it was added as an example without seams")
        return self.done(context, f"GraphSeam: added {entry['name']} to the style set ({entry['seam_edges']} seam "
                                  f"edges; {result['entries']} labelled meshes)")


class GRAPHSEAM_OT_check_executable(bpy.types.Operator):
    bl_idname = "graphseam.check_executable"
    bl_label = "Check graphseam"
    bl_description = "Run the graphseam executable and check that it speaks this add-on's protocol"

    def execute(self, context):
        try:
            info = runner.version(preferences(context).executable)
        except GraphSeamCallError as exc:
            self.report({"ERROR"}, str(exc))
            return {"CANCELLED"}
        self.report({"INFO"}, f"graphseam {info['graphseam']} (protocol {info['version']}); bundled model: "
                              f"{info['bundled_model']}")
        return {"FINISHED"}


class GRAPHSEAM_OT_retrain(bpy.types.Operator):
    bl_idname = "graphseam.retrain"
    bl_label = "Retrain"
    bl_description = ("Train a new model on the style set in the background (the app's retrain) and make it the "
                      "style set's active model; progress in the status bar")

    __annotations__ = {
        "max_epochs": IntProperty(name="Max epochs", default=0, min=0, description="0: the app's retrain settings"),
        "max_seconds": FloatProperty(name="Max seconds", default=0.0, min=0.0,
                                     description="0: the app's retrain settings")}

    def _start(self, context):
        from . import jobs

        prefs = preferences(context)
        if jobs.current() is not None:
            self.report({"WARNING"}, "a retrain is already running")
            return None
        if not prefs.style_set_dir:
            self.report({"ERROR"}, "no style set folder is set: set it in Edit > Preferences > Add-ons > GraphSeam")
            return None
        try:
            return jobs.start(prefs.executable, bpy.path.abspath(prefs.style_set_dir), self.max_epochs or None,
                              self.max_seconds or None)
        except GraphSeamCallError as exc:
            self.report({"ERROR"}, str(exc))
            return None

    def invoke(self, context, event):
        if self._start(context) is None:
            return {"CANCELLED"}
        wm = context.window_manager
        self._timer = wm.event_timer_add(0.5, window=context.window)
        wm.modal_handler_add(self)
        return {"RUNNING_MODAL"}

    def modal(self, context, event):
        from . import jobs

        if event.type != "TIMER":
            return {"PASS_THROUGH"}
        if jobs.tick(context) == "running":
            return {"PASS_THROUGH"}
        context.window_manager.event_timer_remove(self._timer)
        return self._finish(context)

    def execute(self, context):
        """Without a window (Python, headless): wait for the run, printing its progress line by line."""
        from . import jobs

        if self._start(context) is None:
            return {"CANCELLED"}
        jobs.current().wait(on_progress=lambda run: jobs.tick(context, echo=True))
        jobs.tick(context)
        return self._finish(context)

    def _finish(self, context) -> set:
        from . import jobs

        level, message = jobs.finish(context)
        context.scene.graphseam.last_result = message
        self.report({level}, message)
        return {"FINISHED"} if level == "INFO" else {"CANCELLED"}


class GRAPHSEAM_OT_cancel_retrain(bpy.types.Operator):
    bl_idname = "graphseam.cancel_retrain"
    bl_label = "Cancel Retrain"
    bl_description = "Stop the running retrain (nothing is saved; the active model stays)"

    def execute(self, context):
        from . import jobs

        run = jobs.current()
        if run is not None:
            run.cancel()
        return {"FINISHED"}


CLASSES = (GRAPHSEAM_OT_predict_seams, GRAPHSEAM_OT_unwrap, GRAPHSEAM_OT_add_to_style_set,
           GRAPHSEAM_OT_check_executable, GRAPHSEAM_OT_retrain, GRAPHSEAM_OT_cancel_retrain)

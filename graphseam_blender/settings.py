"""The add-on's preferences (where graphseam, the model and the style set are) and the sidebar's settings (bpy)."""

from __future__ import annotations

import json
import os

import bpy
from bpy.props import BoolProperty, EnumProperty, FloatProperty, IntProperty, StringProperty

ADDON = __package__
DEFAULTS_FILE = os.path.join(os.path.dirname(__file__), "defaults.json")


def default_executable() -> str:
    """The command baked in by ``graphseam blender-addon --executable``, else ``graphseam`` (on PATH)."""
    try:
        with open(DEFAULTS_FILE, encoding="utf-8") as fh:
            return str(json.load(fh).get("executable") or "graphseam")
    except (OSError, ValueError, AttributeError):
        return "graphseam"


def default_style_set() -> str:
    """The app's style-set folder: ``$GRAPHSEAM_HOME/style_set``, else ``~/.graphseam/style_set``."""
    home = os.environ.get("GRAPHSEAM_HOME") or os.path.join(os.path.expanduser("~"), ".graphseam")
    return os.path.join(home, "style_set")


class GraphSeamPreferences(bpy.types.AddonPreferences):
    bl_idname = ADDON

    __annotations__ = {  # Blender's property declarations (a dict, so that no linter reads them as types)
        "executable": StringProperty(
            name="graphseam executable", default=default_executable(),
            description="The installed graphseam command (a program on PATH, a full path, or a command line)"),
        "model_dir": StringProperty(
            name="Model folder", subtype="DIR_PATH", default="",
            description="Model to predict with. Empty: the style set's active model (the last retrain's), else "
                        "the model bundled with GraphSeam"),
        "style_set_dir": StringProperty(
            name="Style set folder", subtype="DIR_PATH", default=default_style_set(),
            description="Where Add to style set saves labelled meshes and Retrain trains (the app's style set)"),
    }

    def draw(self, context):
        layout = self.layout
        row = layout.row(align=True)
        row.prop(self, "executable")
        row.operator("graphseam.check_executable", text="", icon="CHECKMARK")
        layout.prop(self, "model_dir")
        layout.prop(self, "style_set_dir")


def preferences(context) -> GraphSeamPreferences:
    return context.preferences.addons[ADDON].preferences


_showing = False  # set while the add-on itself writes the sliders, so that this does not count as the artist's


def _artist_changed(self, context) -> None:
    if not _showing:
        self.use_model_settings = False


def show_params(settings, params: dict) -> None:
    """Put the settings a prediction used into the sliders, without switching off the model's settings."""
    global _showing
    _showing = True
    try:
        settings.threshold = float(params["threshold"])
        settings.skeleton_distance = int(params["skeleton_distance"])
        settings.min_shell_faces = int(params["min_shell_faces"])
    finally:
        _showing = False


class GraphSeamSettings(bpy.types.PropertyGroup):
    __annotations__ = {
        "use_model_settings": BoolProperty(
            name="Model's settings", default=True,
            description="Post-process with the settings tuned for the model (the sliders then show what was used); "
                        "moving a slider switches to your own"),
        "threshold": FloatProperty(name="Threshold", min=0.0, max=1.0, default=0.3, precision=2, step=1,
                                   update=_artist_changed, description="Seam probability threshold"),
        "skeleton_distance": IntProperty(
            name="Skeleton distance", min=0, max=16, soft_max=10, default=0, update=_artist_changed,
            description="Thinning distance in edges: seam bands this wide become one line"),
        "min_shell_faces": IntProperty(
            name="Min shell size", min=0, soft_max=2000, default=25, update=_artist_changed,
            description="Shells with fewer triangles than this are merged into a neighbour"),
        "unwrap_method": EnumProperty(name="Unwrap", default="GRAPHSEAM", items=[
            ("GRAPHSEAM", "GraphSeam", "GraphSeam flattens (LSCM, then SLIM) and packs the shells of the marked "
                                       "seams"),
            ("BLENDER", "Blender", "Blender's own unwrap of the marked seams")]),
        "quality": EnumProperty(name="Quality", default="final", items=[
            ("final", "Final", "LSCM then SLIM: low distortion, no flipped faces"),
            ("preview", "Preview", "LSCM only: fast")]),
        "blender_method": EnumProperty(name="Method", default="ANGLE_BASED", items=[
            ("ANGLE_BASED", "Angle Based", "Blender's ABF++ unwrap"),
            ("CONFORMAL", "Conformal", "Blender's LSCM unwrap")]),
        "entry_name": StringProperty(name="Entry name", default="",
                                     description="Name of the style-set entry (empty: the object's name)"),
        "last_result": StringProperty(name="Last result", default=""),
    }


CLASSES = (GraphSeamPreferences, GraphSeamSettings)

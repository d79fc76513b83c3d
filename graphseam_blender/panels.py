"""The GraphSeam sidebar tab in the 3D view and in the UV editor (bpy)."""

from __future__ import annotations

import bpy

from . import jobs, runner


def draw_panel(layout, context) -> None:
    settings = context.scene.graphseam
    obj = context.active_object
    if obj is None or obj.type != "MESH":
        layout.label(text="Select a mesh object", icon="INFO")

    box = layout.box()
    box.label(text="Seams", icon="MOD_EDGESPLIT")
    box.prop(settings, "use_model_settings")
    col = box.column(align=True)
    col.prop(settings, "threshold", slider=True)
    col.prop(settings, "skeleton_distance")
    col.prop(settings, "min_shell_faces")
    box.operator("graphseam.predict_seams", icon="PLAY")

    box = layout.box()
    box.label(text="UV map", icon="UV")
    box.row().prop(settings, "unwrap_method", expand=True)
    box.prop(settings, "blender_method" if settings.unwrap_method == "BLENDER" else "quality")
    box.operator("graphseam.unwrap", icon="UV_DATA")

    box = layout.box()
    box.label(text="Style set", icon="BOOKMARKS")
    box.prop(settings, "entry_name")
    box.operator("graphseam.add_to_style_set", icon="ADD")
    run = jobs.current()
    if run is None:
        box.operator("graphseam.retrain", icon="FILE_REFRESH")
    else:
        box.label(text=runner.status_text(run, width=10), icon="TIME")
        box.operator("graphseam.cancel_retrain", icon="CANCEL")
    if settings.last_result:
        layout.label(text=settings.last_result)


class _GraphSeamSidebar:
    """What both sidebar panels share (Blender's mixin idiom: the panel classes add the editor)."""

    bl_label = "GraphSeam"
    bl_region_type = "UI"
    bl_category = "GraphSeam"

    def draw(self, context):
        draw_panel(self.layout, context)


class GRAPHSEAM_PT_view3d(_GraphSeamSidebar, bpy.types.Panel):
    bl_idname = "GRAPHSEAM_PT_view3d"
    bl_space_type = "VIEW_3D"


class GRAPHSEAM_PT_uv(_GraphSeamSidebar, bpy.types.Panel):
    bl_idname = "GRAPHSEAM_PT_uv"
    bl_space_type = "IMAGE_EDITOR"


CLASSES = (GRAPHSEAM_PT_view3d, GRAPHSEAM_PT_uv)

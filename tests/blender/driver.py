"""Drives Blender (the ``bpy`` module, in its own venv) through the GraphSeam add-on for tests/blender.

    .venv-blender/bin/python tests/blender/driver.py PLAN.json OUT.json

PLAN: ``zip`` (the add-on built by ``graphseam blender-addon``), ``executable``, ``style_set``, ``meshes`` (each
``path``, ``name`` and ``steps``), optional ``retrain`` (``max_epochs``). Each step is one operator call; after it
the driver records the mesh's seams and UVs (in Blender's own order, read with plain bpy, not the add-on's code),
so the test can compare them with what core.pipeline computes for the same mesh. Runs in Blender's Python 3.11
with numpy<2 and no GraphSeam: it must stay pure bpy + standard library.
"""

import json
import os
import sys
import time
from array import array

import bpy

ADDON = "graphseam_blender"


def raw_mesh(mesh) -> dict:
    """Blender's mesh data as plain lists, read directly (vertex, edge, polygon and loop order as Blender has it)."""
    co = array("f", [0.0]) * (3 * len(mesh.vertices))
    mesh.vertices.foreach_get("co", co)
    edges = array("i", [0]) * (2 * len(mesh.edges))
    mesh.edges.foreach_get("vertices", edges)
    sizes = [p.loop_total for p in mesh.polygons]
    corners = [mesh.loops[i].vertex_index for p in mesh.polygons for i in range(p.loop_start, p.loop_start + p.loop_total)]
    return {"vertices": co.tolist(), "edges": edges.tolist(), "polygon_sizes": sizes, "polygon_vertices": corners}


def state(mesh) -> dict:
    """The seams (edge indices) and the active UV map (per polygon corner, flat) Blender has now."""
    seams = [e.index for e in mesh.edges if e.use_seam]
    uv = []
    layer = mesh.uv_layers.active
    if layer is not None:
        uv = [x for p in mesh.polygons for i in range(p.loop_start, p.loop_start + p.loop_total)
              for x in layer.data[i].uv]
    return {"seams": seams, "uv": uv, "uv_layer": layer.name if layer else None,
            "uv_layers": [lay.name for lay in mesh.uv_layers]}


ICONS = set(bpy.types.UILayout.bl_rna.functions["prop"].parameters["icon"].enum_items.keys())


class Layout:
    """Stands in for a UILayout outside a redraw: records what a draw function asks for, and fails the way the
    real one would on a property, operator or icon that does not exist."""

    def __init__(self, log: list):
        self.log = log

    def box(self):
        return self

    def row(self, **_):
        return self

    def column(self, **_):
        return self

    def _icon(self, icon):
        assert icon in ICONS, f"no icon {icon!r}"

    def label(self, text="", icon="NONE"):
        self._icon(icon)
        self.log.append(["label", text])

    def prop(self, data, name, **kw):
        assert name in data.bl_rna.properties, f"no property {name!r}"
        self._icon(kw.get("icon", "NONE"))
        self.log.append(["prop", name])

    def operator(self, idname, icon="NONE", **_):
        module, name = idname.split(".")
        assert hasattr(getattr(bpy.ops, module), name), f"no operator {idname}"
        self._icon(icon)
        self.log.append(["operator", idname])


class PrefsView:
    def __init__(self, prefs, layout):
        self.layout, self._prefs = layout, prefs

    def __getattr__(self, name):
        return getattr(self._prefs, name)


def drawn(module) -> dict:
    """What the sidebar panel and the preferences draw (through :class:`Layout`)."""
    panel, prefs = [], []
    sys.modules[f"{ADDON}.panels"].draw_panel(Layout(panel), bpy.context)
    addon_prefs = bpy.context.preferences.addons[ADDON].preferences
    type(addon_prefs).draw(PrefsView(addon_prefs, Layout(prefs)), bpy.context)
    return {"panel": panel, "preferences": prefs}


def install(plan: dict) -> dict:
    bpy.ops.preferences.addon_install(filepath=plan["zip"], overwrite=True)
    bpy.ops.preferences.addon_enable(module=ADDON)
    prefs = bpy.context.preferences.addons[ADDON].preferences
    prefs.executable = plan["executable"]
    prefs.style_set_dir = plan["style_set"]
    prefs.model_dir = plan.get("model", "")
    ops = sorted(name for name in dir(bpy.ops.graphseam) if not name.startswith("_"))
    panels = sorted(name for name in dir(bpy.types) if name.startswith("GRAPHSEAM_PT_"))
    module = sys.modules[ADDON]
    return {"operators": ops, "panels": panels, "addon_file": module.__file__, "executable_default": prefs.executable,
            "drawn": drawn(module)}


def load(path: str, name: str):
    for obj in list(bpy.data.objects):
        bpy.data.objects.remove(obj, do_unlink=True)
    bpy.ops.wm.obj_import(filepath=path)
    obj = bpy.context.selected_objects[0]
    obj.name = name
    bpy.context.view_layer.objects.active = obj
    return obj


def run_step(obj, step: dict) -> dict:
    settings = bpy.context.scene.graphseam
    for key, value in step.get("settings", {}).items():
        setattr(settings, key, value)
    prefs = bpy.context.preferences.addons[ADDON].preferences
    saved = {key: getattr(prefs, key) for key in step.get("prefs", {})}
    for key, value in step.get("prefs", {}).items():
        setattr(prefs, key, value)
    if step.get("edit_mode"):
        bpy.ops.object.mode_set(mode="EDIT")
    t = time.perf_counter()
    error = None
    try:
        outcome = getattr(bpy.ops.graphseam, step["op"])(**step.get("args", {}))
    except RuntimeError as exc:  # an operator that reports an error raises it when called from Python
        outcome, error = {"CANCELLED"}, str(exc).strip()
    seconds = time.perf_counter() - t
    for key, value in saved.items():  # a step's preferences hold for that step only
        setattr(prefs, key, value)
    mode = obj.mode
    if mode != "OBJECT":
        bpy.ops.object.mode_set(mode="OBJECT")
    return {"op": step["op"], "outcome": sorted(outcome), "seconds": seconds, "mode_after": mode,
            "message": settings.last_result, "error": error, "use_model_settings": settings.use_model_settings,
            "sliders": [settings.threshold, settings.skeleton_distance, settings.min_shell_faces],
            **state(obj.data)}


def main(plan_path: str, out_path: str) -> None:
    with open(plan_path, encoding="utf-8") as fh:
        plan = json.load(fh)
    out = {"blender": bpy.app.version_string, "install": install(plan), "meshes": []}
    for item in plan["meshes"]:
        obj = load(item["path"], item["name"])
        before = raw_mesh(obj.data)
        steps = []
        for step in item["steps"]:
            print(f"driver: {item['name']}: {step['op']}", flush=True)
            steps.append(run_step(obj, step))
            print(f"driver: -> {steps[-1]['outcome']} in {steps[-1]['seconds']:.1f} s: {steps[-1]['message']}", flush=True)
        out["meshes"].append({"name": item["name"], "before": before, "after": raw_mesh(obj.data), "steps": steps})
    if plan.get("retrain"):
        t = time.perf_counter()
        outcome = bpy.ops.graphseam.retrain(**plan["retrain"])
        out["retrain"] = {"outcome": sorted(outcome), "seconds": time.perf_counter() - t,
                          "message": bpy.context.scene.graphseam.last_result}
    with open(out_path, "w", encoding="utf-8") as fh:
        json.dump(out, fh)


if __name__ == "__main__":
    main(sys.argv[1], sys.argv[2])
    sys.stdout.flush()
    sys.stderr.flush()
    # The bpy 4.2 pip module can crash while it tears down at interpreter exit once an add-on registered classes
    # (a segfault after everything here is done and written): leave without that teardown.
    os._exit(0)

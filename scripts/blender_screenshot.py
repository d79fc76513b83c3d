"""Render docs/blender-predict.png: Blender after GraphSeam's Predict Seams, headless.

    bash scripts/blender_env.sh                     # once: the bpy venv (.venv-blender)
    .venv-blender/bin/python scripts/blender_screenshot.py [--mesh OBJ] [--out PNG] [--executable CMD]

Runs in Blender's own Python (the bpy pip package, no GraphSeam imports): builds the add-on with
``graphseam blender-addon``, installs and enables it, imports the mesh, runs ``bpy.ops.graphseam.predict_seams()``
and renders the result with Workbench the way the 3D view shows a mesh in edit mode: a grey solid surface, its
edges as a thin dark wire, and the edges Blender now has marked as seams (``edge.use_seam``) in the theme's seam
red, from the front and from the back.
"""

from __future__ import annotations

import argparse
import math
import os
import shlex
import subprocess
import sys
import tempfile
from pathlib import Path

import bpy
from mathutils import Matrix, Vector

ROOT = Path(__file__).resolve().parents[1]
ADDON = "graphseam_blender"
SEAM_RED = (0.86, 0.15, 0.07, 1.0)  # Blender's default theme colour for seams
WIRE = (0.08, 0.08, 0.08, 1.0)
SURFACE = (0.62, 0.62, 0.63, 1.0)
BACKGROUND = (0.046, 0.046, 0.046)  # linear: the 3D view's default background grey (#3d3d3d)


def install_addon(executable: str, model: str) -> None:
    with tempfile.TemporaryDirectory() as tmp:
        zip_path = os.path.join(tmp, "graphseam.zip")
        subprocess.run(shlex.split(executable) + ["blender-addon", "--out", zip_path], check=True,
                       capture_output=True)
        bpy.ops.preferences.addon_install(filepath=zip_path, overwrite=True)
    bpy.ops.preferences.addon_enable(module=ADDON)
    prefs = bpy.context.preferences.addons[ADDON].preferences
    prefs.executable = executable
    prefs.model_dir = model


def predict(mesh_path: str):
    """Import the mesh and run the add-on's Predict Seams on it; returns the object and the report line."""
    for obj in list(bpy.data.objects):
        bpy.data.objects.remove(obj, do_unlink=True)
    bpy.ops.wm.obj_import(filepath=mesh_path)
    obj = bpy.context.selected_objects[0]
    bpy.context.view_layer.objects.active = obj
    bpy.ops.graphseam.predict_seams()
    return obj, bpy.context.scene.graphseam.last_result


def edge_curve(name: str, obj, edges, radius: float, color) -> bpy.types.Object:
    """A tube along each of ``edges`` (vertex pairs of ``obj``'s mesh), in world space."""
    curve = bpy.data.curves.new(name, type="CURVE")
    curve.dimensions = "3D"
    curve.bevel_depth = radius
    curve.bevel_resolution = 2
    curve.use_fill_caps = True
    world = obj.matrix_world
    verts = obj.data.vertices
    for a, b in edges:
        spline = curve.splines.new("POLY")
        spline.points.add(1)
        for point, v in zip(spline.points, (a, b)):
            point.co = (*(world @ verts[v].co), 1.0)
    out = bpy.data.objects.new(name, curve)
    out.color = color
    bpy.context.scene.collection.objects.link(out)
    return out


def dress(obj, offset: Vector, turn: float, radius: float) -> None:
    """Place ``obj`` (turned by ``turn`` about the vertical) at ``offset`` and add its wire and seam tubes."""
    obj.matrix_world = Matrix.Translation(offset) @ Matrix.Rotation(turn, 4, "Z") @ obj.matrix_world
    obj.color = SURFACE
    for polygon in obj.data.polygons:
        polygon.use_smooth = True
    bpy.context.view_layer.update()
    edges = [tuple(e.vertices) for e in obj.data.edges]
    seams = [tuple(e.vertices) for e in obj.data.edges if e.use_seam]
    edge_curve(f"{obj.name}_wire", obj, edges, radius * 0.18, WIRE)
    edge_curve(f"{obj.name}_seams", obj, seams, radius, SEAM_RED)


def world_bounds(objects) -> tuple[Vector, Vector]:
    pts = [o.matrix_world @ Vector(c) for o in objects for c in o.bound_box]
    lo = Vector((min(p.x for p in pts), min(p.y for p in pts), min(p.z for p in pts)))
    hi = Vector((max(p.x for p in pts), max(p.y for p in pts), max(p.z for p in pts)))
    return lo, hi


def camera_on(lo: Vector, hi: Vector, aspect: float) -> None:
    """An orthographic camera looking at the box ``lo..hi`` slightly from above, framing it with a margin."""
    scene = bpy.context.scene
    cam = bpy.data.objects.new("Camera", bpy.data.cameras.new("Camera"))
    scene.collection.objects.link(cam)
    scene.camera = cam
    center, size = (lo + hi) / 2, hi - lo
    direction = Vector((0.0, -1.0, 0.18)).normalized()
    cam.location = center + direction * (size.length * 2.0)
    cam.rotation_euler = (-direction).to_track_quat("-Z", "Y").to_euler()
    cam.data.type = "ORTHO"
    cam.data.ortho_scale = max(size.x, size.z * aspect) * 1.08
    cam.data.clip_end = size.length * 10


def render_settings(width: int, height: int, out: str) -> None:
    scene = bpy.context.scene
    scene.render.engine = "BLENDER_WORKBENCH"
    scene.render.resolution_x, scene.render.resolution_y = width, height
    scene.render.resolution_percentage = 100
    scene.render.film_transparent = False
    shading = scene.display.shading
    shading.light = "STUDIO"
    shading.color_type = "OBJECT"
    shading.show_cavity = True
    shading.cavity_type = "WORLD"
    shading.show_specular_highlight = True
    scene.display.render_aa = "16"
    if scene.world is None:
        scene.world = bpy.data.worlds.new("World")
    scene.world.color = BACKGROUND
    scene.view_settings.view_transform = "Standard"
    scene.render.image_settings.file_format = "PNG"
    scene.render.filepath = out


def main(argv=None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    parser.add_argument("--mesh", default=str(ROOT.parent / "shared" / "data" / "makehuman" / "proxymeshes" /
                                              "female1605.obj"))
    parser.add_argument("--out", default=str(ROOT / "docs" / "blender-predict.png"))
    parser.add_argument("--executable", default="graphseam", help="the graphseam command line")
    parser.add_argument("--model", default="", help="model folder for the add-on's preference (default: its own "
                                                    "default, the bundled model)")
    parser.add_argument("--size", default="1600x1000")
    args = parser.parse_args(argv)
    width, height = (int(x) for x in args.size.split("x"))
    install_addon(args.executable, args.model)
    front, message = predict(args.mesh)
    print(message, flush=True)
    back = front.copy()
    bpy.context.scene.collection.objects.link(back)
    lo, hi = world_bounds([front])
    radius = (hi - lo).length * 0.0016
    gap = (hi - lo).x * 1.25
    dress(front, Vector((-gap / 2, 0, 0)), 0.0, radius)
    dress(back, Vector((gap / 2, 0, 0)), math.pi, radius)
    bpy.context.view_layer.update()
    camera_on(*world_bounds([front, back]), width / height)
    render_settings(width, height, str(Path(args.out).resolve()))
    bpy.ops.render.render(write_still=True)
    print(f"wrote {args.out}", flush=True)
    return 0


if __name__ == "__main__":
    code = main(sys.argv[1:])
    sys.stdout.flush()
    os._exit(code)  # bpy 4.2 (pip) can crash tearing down registered add-on classes at exit

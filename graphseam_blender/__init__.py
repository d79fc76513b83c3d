"""GraphSeam for Blender: predict UV seams in a studio's style, unwrap, and label examples where artists work.

Pure bpy and standard library: every action runs the installed ``graphseam`` in a subprocess (files in, JSON out;
docs/blender.md), so Blender's own Python needs no numpy 2 or torch. Build the installable zip with
``graphseam blender-addon --out graphseam.zip``. The pure-Python modules (:mod:`.protocol`, :mod:`.mapping`,
:mod:`.runner`) import without bpy; the others are imported by :func:`register`.
"""

bl_info = {
    "name": "GraphSeam",
    "author": "GraphSeam",
    "version": (0, 1, 0),
    "blender": (4, 2, 0),
    "location": "3D View and UV Editor > Sidebar > GraphSeam",
    "description": "Predict UV seams in your studio's style, unwrap with GraphSeam, label and retrain",
    "category": "UV",
}


def _classes():
    from . import operators, panels, settings

    return settings.CLASSES + operators.CLASSES + panels.CLASSES


def register():
    import bpy

    from .settings import GraphSeamSettings

    for cls in _classes():
        bpy.utils.register_class(cls)
    bpy.types.Scene.graphseam = bpy.props.PointerProperty(type=GraphSeamSettings)


def unregister():
    import bpy

    from . import jobs

    run = jobs.current()
    if run is not None:
        run.cancel()
    del bpy.types.Scene.graphseam
    for cls in reversed(_classes()):
        bpy.utils.unregister_class(cls)

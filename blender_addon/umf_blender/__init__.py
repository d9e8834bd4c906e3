"""UMF: text-to-motion for N people in Blender (Unified Motion Flow, C++ core)."""
bl_info = {
    "name": "UMF Text to Motion",
    "author": "UMF project",
    "version": (0, 1, 0),
    "blender": (3, 4, 0),
    "location": "3D Viewport > Sidebar > UMF",
    "description": "Generate motion for several people from a text prompt; retarget and export it",
    "category": "Animation",
}

import bpy  # noqa: E402

from . import export_ops, generate_ops, jobs, panel, preferences, properties, retarget_ops  # noqa: E402

classes = (
    *preferences.classes,
    *properties.classes,
    *generate_ops.classes,
    *retarget_ops.classes,
    *export_ops.classes,
    *panel.classes,
)


def register():
    for cls in classes:
        bpy.utils.register_class(cls)
    properties.register_properties()


def unregister():
    jobs.stop_all()
    jobs.forget_engines()
    properties.unregister_properties()
    for cls in reversed(classes):
        bpy.utils.unregister_class(cls)

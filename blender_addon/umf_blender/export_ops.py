"""Writing the last generation through the core's writers: BVH (one file per
agent), FBX and glTF, optionally retargeted onto the target rig."""
import os

import bpy

from . import engine, jobs, preferences, retarget_ops

# Per format, the extensions the core writes it for; the first is the one given to other names.
EXTENSIONS = {"FBX": (".fbx",), "GLTF": (".glb", ".gltf"), "BVH": (".bvh",)}


def with_format_extension(path, fmt):
    """path with an extension of format fmt: kept if it has one, else its extension replaced, as
    Blender's exporters do with check_extension (the core writes the format the extension names)."""
    root, ext = os.path.splitext(path)
    if not os.path.basename(path) or ext.lower() in EXTENSIONS[fmt]:
        return path
    return root + EXTENSIONS[fmt][0]


def export_last(context, path, rig_object=None, bone_map="auto"):
    """Returns the files written."""
    directory = os.path.dirname(os.path.abspath(path))
    if not os.path.isdir(directory):
        raise engine.EngineError(f"Folder does not exist: {directory}")
    eng = jobs.get_engine(preferences.get(context))
    scene = engine.scene_from_json_text(eng, retarget_ops.last_scene_json(context))
    rig = retarget_ops.armature_rig_json(rig_object) if rig_object is not None else None
    if rig is None or eng.module is not None:
        return eng.export(scene, path, rig=rig, bone_map=bone_map)
    # The command line reads the rig from a file: a temporary one, removed afterwards.
    import json  # noqa: PLC0415
    import tempfile  # noqa: PLC0415
    handle, rig_path = tempfile.mkstemp(suffix=".json", prefix="umf-rig-")
    try:
        with os.fdopen(handle, "w") as f:
            json.dump(rig, f)
        return eng.export(scene, path, rig=rig_path, bone_map=bone_map)
    finally:
        os.remove(rig_path)


class UMF_OT_export(bpy.types.Operator):
    bl_idname = "umf.export"
    bl_label = "Export"
    bl_description = "Write the last generated scene as BVH, FBX or glTF"

    # SKIP_SAVE: else the file browser reopens with the last name, whatever format is chosen now.
    filepath: bpy.props.StringProperty(subtype="FILE_PATH", options={"SKIP_SAVE"})
    format: bpy.props.EnumProperty(items=[("FBX", "FBX", ""), ("GLTF", "glTF", ""), ("BVH", "BVH", "")],
                                   default="FBX")
    use_target_rig: bpy.props.BoolProperty(name="On Target Rig", default=False,
                                           description="Retarget onto the panel's target rig")

    def invoke(self, context, event):
        self.format = context.scene.umf.export_format
        self.filepath = with_format_extension(self.filepath or "umf_scene", self.format)
        context.window_manager.fileselect_add(self)
        return {"RUNNING_MODAL"}

    def check(self, context):
        """The file browser calls this on every change: the name follows the chosen format."""
        path = with_format_extension(self.filepath, self.format)
        changed = path != self.filepath
        self.filepath = path
        return changed

    def execute(self, context):
        path = bpy.path.abspath(self.filepath)
        if not path:
            self.report({"ERROR"}, "No output file given")
            return {"CANCELLED"}
        if not os.path.isdir(path):
            path = with_format_extension(path, self.format)
        if os.path.isdir(path):
            self.report({"ERROR"}, f"{path} is a folder: give a file name")
            return {"CANCELLED"}
        s = context.scene.umf
        try:
            written = export_last(context, path, s.target_rig if self.use_target_rig else None, s.bone_map)
        except engine.EngineError as e:
            self.report({"ERROR"}, str(e))
            return {"CANCELLED"}
        self.report({"INFO"}, "Wrote " + ", ".join(written))
        return {"FINISHED"}


classes = (UMF_OT_export,)

"""The add-on's settings stored in the .blend: the panel's inputs (scene.umf)."""
import bpy

BONE_MAP_ITEMS = [
    ("auto", "Auto-detect", "Find the bones by name presets, else by the rest pose's shape"),
    ("rigify", "Rigify", "Rigify metarig and DEF- bone names"),
    ("mixamo", "Mixamo", "mixamorig: names"),
    ("unreal", "Unreal", "Unreal Engine mannequin names"),
    ("cmu", "CMU", "CMU motion-capture BVH names"),
    ("smpl", "SMPL", "SMPL joint names"),
]


def is_armature(self, obj):
    return obj.type == "ARMATURE"


class UMF_PG_settings(bpy.types.PropertyGroup):
    prompt: bpy.props.StringProperty(name="Prompt", description="What the people do",
                                     default="two people shake hands")
    # min 0 (soft min 1) so that a script setting 0 gets a report from the operator, not a silent clamp.
    agents: bpy.props.IntProperty(name="Agents", description="Number of people", default=2, min=0, soft_min=1,
                                  max=10)
    seconds: bpy.props.FloatProperty(name="Seconds", description="Duration of the motion", default=4.0, min=0.5,
                                     max=20.0)
    seed: bpy.props.IntProperty(name="Seed", description="Same seed, same motion", default=0, min=0)
    guidance: bpy.props.FloatProperty(name="Guidance", description="Classifier-free guidance scale, for every person (1: none)",
                                      default=3.0, min=1.0, max=10.0)
    keep_apart: bpy.props.BoolProperty(name="Keep Apart", default=True,
                                       description="Shift people apart where their bodies overlap or come within 5 cm")
    quality: bpy.props.EnumProperty(name="Quality", items=[
        ("FAST", "Fast", "P-Flow 20+5 steps, S-Flow 8"),
        ("DEFAULT", "Default", "P-Flow 45+5 steps, S-Flow 10"),
        ("HIGH", "High", "P-Flow 90+10 steps, S-Flow 20"),
    ], default="DEFAULT")
    target_rig: bpy.props.PointerProperty(name="Target Rig", type=bpy.types.Object, poll=is_armature,
                                          description="Optional: also retarget the first agent onto this armature")
    bone_map: bpy.props.EnumProperty(name="Bone Map", items=BONE_MAP_ITEMS, default="auto")
    retarget_agent: bpy.props.IntProperty(name="Agent", description="Which generated agent to retarget (1 = first)",
                                          default=1, min=1, max=10)
    replace_previous: bpy.props.BoolProperty(name="Replace Previous", default=True,
                                             description="Remove the previous generation's collection")
    with_mesh: bpy.props.BoolProperty(name="Body Meshes", default=True, description="A simple body per agent")
    # Bookkeeping shown in the panel.
    last_collection: bpy.props.StringProperty(name="Last Collection", default="")
    generation_count: bpy.props.IntProperty(default=0)
    status: bpy.props.StringProperty(default="")
    export_format: bpy.props.EnumProperty(name="Format", items=[
        ("FBX", "FBX", "One file, one armature per agent"),
        ("GLTF", "glTF", "One .glb file, one skeleton per agent"),
        ("BVH", "BVH", "One file per agent"),
    ], default="FBX")


classes = (UMF_PG_settings,)


def register_properties():
    bpy.types.Scene.umf = bpy.props.PointerProperty(type=UMF_PG_settings)


def unregister_properties():
    del bpy.types.Scene.umf

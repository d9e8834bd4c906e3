"""Writes Blender's human metarig (the Rigify add-on's "Human" armature) as a
rig JSON and as FBX, for the C++ retargeting tests.

    blender -b --factory-startup --python-exit-code 1 -P export_metarig.py -- OUT_DIR [--generate]

OUT_DIR receives:
  metarig.json          the metarig in the rig JSON format of umf::rig_to_json
                        (bone names, parents, rest local transforms; metres, Y up)
  metarig.fbx           the same armature through Blender's own FBX exporter
  metarig.dae, .glb     the same through the Collada and glTF exporters, when they work
  metarig_bones.json    per bone: Blender's head and tail in Y-up metres, for checks
  rigify_generated.json with --generate: the rig Rigify generates from it (DEF-
                        deform bones and all the others); takes minutes here

Blender is Z up with the metarig facing -Y; a Blender point (x, y, z) is the
Y-up point (x, z, -y), so the rig faces +Z with its left side (.L) on +X, as
the project's SMPL skeleton does.
"""
import json
import os
import sys

import addon_utils
import bpy

# The rig JSON is written by the add-on's own function, so the C++ tests read
# exactly what the add-on sends the core.
sys.path.insert(0, os.path.join(os.path.dirname(os.path.abspath(__file__)), "..", "..", "blender_addon"))
from umf_blender.retarget_ops import Z_UP_TO_Y_UP, armature_rig_json, parents_first  # noqa: E402


def heads_and_tails(obj, metres_per_unit):
    """Blender's own bone heads and tails, independent of the rig JSON."""
    out = {}
    for bone in obj.data.bones:
        head = Z_UP_TO_Y_UP @ obj.matrix_world @ bone.head_local
        tail = Z_UP_TO_Y_UP @ obj.matrix_world @ bone.tail_local
        out[bone.name] = {"head": list(head * metres_per_unit), "tail": list(tail * metres_per_unit),
                          "parent": bone.parent.name if bone.parent else None}
    return out


def write_json(path, data):
    with open(path, "w") as f:
        json.dump(data, f, indent=1)


def main():
    out_dir = sys.argv[sys.argv.index("--") + 1]
    os.makedirs(out_dir, exist_ok=True)
    addon_utils.enable("rigify", default_set=True, handle_error=None)
    if not hasattr(bpy.ops.object, "armature_human_metarig_add"):
        raise RuntimeError("the rigify add-on did not register armature_human_metarig_add")
    bpy.ops.object.armature_human_metarig_add()
    metarig = bpy.context.active_object
    if metarig is None or metarig.type != "ARMATURE":
        raise RuntimeError("armature_human_metarig_add did not leave an armature selected")
    metres = bpy.context.scene.unit_settings.scale_length

    write_json(os.path.join(out_dir, "metarig.json"), armature_rig_json(metarig))
    write_json(os.path.join(out_dir, "metarig_bones.json"), heads_and_tails(metarig, metres))
    print("metarig bones:", len(metarig.data.bones))
    for bone in parents_first(metarig.data.bones):
        print("  ", bone.name, "<-", bone.parent.name if bone.parent else "-")

    bpy.ops.object.select_all(action="DESELECT")
    metarig.select_set(True)
    bpy.context.view_layer.objects.active = metarig
    result = bpy.ops.export_scene.fbx(filepath=os.path.join(out_dir, "metarig.fbx"), use_selection=True,
                                      object_types={"ARMATURE"}, add_leaf_bones=False, bake_anim=False)
    if result != {"FINISHED"}:
        raise RuntimeError(f"Blender's FBX exporter returned {result}")

    # Other exporters are optional extras for the reader's tests.
    for name, export in (("metarig.dae", lambda p: bpy.ops.wm.collada_export(filepath=p, selected=True)),
                         ("metarig.glb", lambda p: bpy.ops.export_scene.gltf(filepath=p, export_format="GLB",
                                                                             use_selection=True))):
        try:
            print(name, export(os.path.join(out_dir, name)))
        except Exception as e:  # noqa: BLE001
            print(name, "not exported:", e)

    if "--generate" not in sys.argv:
        return
    # The generated rig needs Rigify's generator, which takes minutes on a loaded machine.
    try:
        bpy.ops.pose.rigify_generate()
        generated = [o for o in bpy.context.scene.objects if o.type == "ARMATURE" and o is not metarig]
        if generated:
            rig = generated[0]
            write_json(os.path.join(out_dir, "rigify_generated.json"), armature_rig_json(rig))
            deform = [b.name for b in rig.data.bones if b.name.startswith("DEF-")]
            print("generated rig:", rig.name, len(rig.data.bones), "bones; DEF bones:", " ".join(deform))
    except Exception as e:  # noqa: BLE001 - the metarig files above are what the tests need
        print("rigify generation skipped:", e)


main()

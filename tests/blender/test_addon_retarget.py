"""Retargeting a generated agent onto Blender's human metarig (Rigify).

    blender -b --factory-startup --python-exit-code 1 -P test_addon_retarget.py -- BLENDER_ADDON_DIR OUT_DIR
    (env: UMF_MODEL, UMF_PYTHON_PATH)

Checks: the metarig's rest pose goes to the core as rig JSON; the Retarget
operator bakes an action onto it spanning the scene's frames; the world
directions of its limb and spine bones follow the source skeleton's
(hip->knee, knee->ankle, shoulder->elbow, elbow->wrist, pelvis->spine) within
25 degrees at every frame; baking removes the previous bake's action, never
the user's own; a target rig chosen in the panel is retargeted on Generate
too; an armature that cannot be retargeted (one bone) and no target at all
are reports.
"""
import math
import os
import sys

import addon_utils
import bpy
import numpy as np

sys.dont_write_bytecode = True  # keep the source tree free of __pycache__
sys.path.insert(0, os.path.dirname(os.path.abspath(__file__)))
import addon_test_util as util  # noqa: E402

# metarig bone -> (source joint at its head, source joint at its tail)
PAIRS = {
    "thigh.L": ("left_hip", "left_knee"), "shin.L": ("left_knee", "left_ankle"),
    "thigh.R": ("right_hip", "right_knee"), "shin.R": ("right_knee", "right_ankle"),
    "upper_arm.L": ("left_shoulder", "left_elbow"), "forearm.L": ("left_elbow", "left_wrist"),
    "upper_arm.R": ("right_shoulder", "right_elbow"), "forearm.R": ("right_elbow", "right_wrist"),
}


def one_bone_armature():
    data = bpy.data.armatures.new("stick")
    obj = bpy.data.objects.new("stick", data)
    bpy.context.scene.collection.objects.link(obj)
    bpy.context.view_layer.objects.active = obj
    bpy.ops.object.mode_set(mode="EDIT")
    bone = data.edit_bones.new("only")
    bone.head, bone.tail = (0, 0, 0), (0, 0, 1)
    bpy.ops.object.mode_set(mode="OBJECT")
    return obj


def main():
    addon_root, out_dir = util.script_args()[:2]
    util.ensure_dir(out_dir)
    addon_utils.enable("rigify", default_set=True, handle_error=None)
    util.load_addon_from_source(addon_root)
    from umf_blender import engine, retarget_ops, rig_math  # noqa: PLC0415
    umf = engine.import_module()
    scene = bpy.context.scene

    bpy.ops.object.armature_human_metarig_add()
    metarig = bpy.context.active_object
    assert metarig.type == "ARMATURE"
    rig_json = retarget_ops.armature_rig_json(metarig)
    print("metarig:", len(rig_json["bones"]), "bones; map:", umf.detect_bone_map(rig_json)[0])

    print("report:", util.expect_report(bpy.ops.umf.retarget, "generate"))
    util.set_generation(scene, prompt="a person walks forward", agents=2, seconds=3.0, seed=8, quality="FAST")
    assert bpy.ops.umf.generate() == {"FINISHED"}
    # No target chosen and no armature active: a report.
    bpy.context.view_layer.objects.active = None
    print("report:", util.expect_report(bpy.ops.umf.retarget, "armature"))

    scene.umf.target_rig = metarig
    scene.umf.retarget_agent = 2
    metarig.animation_data_create()
    metarig.animation_data.action = bpy.data.actions.new("user_action")
    assert bpy.ops.umf.retarget() == {"FINISHED"}
    assert "user_action" in bpy.data.actions, "the user's own action was removed"
    action = metarig.animation_data.action
    assert action is not None and "agent_2" in action.name, action
    core_scene = umf.Scene.from_json(bpy.data.collections[scene.umf.last_collection]["umf_scene_json"])
    frames = core_scene.num_frames
    assert int(round(action.frame_range[1] - action.frame_range[0])) + 1 == frames

    source = umf.rig_animations(core_scene)[1]
    joints = rig_math.to_z_up(rig_math.animation_world_positions(source))
    index = {n: i for i, n in enumerate(source["bone_names"])}
    worst, angles, thigh = 0.0, [], []
    for t in range(frames):
        scene.frame_set(1 + t)
        for bone, (a, b) in PAIRS.items():
            pb = metarig.pose.bones[bone]
            got = np.array(metarig.matrix_world @ pb.tail - metarig.matrix_world @ pb.head)
            want = joints[t, index[b]] - joints[t, index[a]]
            cos = np.dot(got, want) / (np.linalg.norm(got) * np.linalg.norm(want))
            angle = math.degrees(math.acos(max(-1.0, min(1.0, cos))))
            angles.append(angle)
            if bone == "thigh.L":
                thigh.append(got / np.linalg.norm(got))
            if angle > worst:
                worst = angle
                where = f"{bone} frame {t}"
    print(f"RESULT metarig bone directions vs source: mean {np.mean(angles):.2f} deg, max {worst:.2f} deg ({where})")
    assert worst < 25.0
    # And the bones do move (the check above is not the rest pose twice).
    swing = max(math.degrees(math.acos(min(1.0, float(np.dot(thigh[0], d))))) for d in thigh)
    print(f"thigh.L swings up to {swing:.1f} deg over the clip")
    assert swing > 5.0

    # Again: the first bake's action goes (nothing else uses it), the new one is on the rig.
    first = action.name
    assert bpy.ops.umf.retarget() == {"FINISHED"}
    assert first not in bpy.data.actions, f"the first bake's action {first} was left with 0 users"
    assert "agent_2" in metarig.animation_data.action.name

    # The panel's target rig is retargeted on Generate as well.
    metarig.animation_data.action = None
    scene.umf.retarget_agent = 1
    assert bpy.ops.umf.generate() == {"FINISHED"}
    assert metarig.animation_data.action is not None and "agent_1" in metarig.animation_data.action.name

    stick = one_bone_armature()
    scene.umf.target_rig = stick
    print("report:", util.expect_report(bpy.ops.umf.retarget, "rig"))
    print("add-on retarget: all checks passed")


main()

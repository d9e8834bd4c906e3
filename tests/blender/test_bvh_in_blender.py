"""Opens a BVH written by `umf data bvh` in Blender's own BVH importer and
checks it against the project's BVH reader.

    blender -b --factory-startup --python-exit-code 1 -P test_bvh_in_blender.py -- FILE.bvh POSITIONS.json

POSITIONS.json is what `umf data bvh --positions-json` writes: the file's joint
world positions (metres, Y up) as read back by the project's reader. Checks:
the armature has the 22 SMPL bones, the action spans the file's frames, and
bone heads match the reader's joints within 1 cm (Blender is Z up: a Y-up
point (x, y, z) imports as (x, -z, y)).
"""
import json
import os
import sys

import bpy

sys.dont_write_bytecode = True  # keep the source tree free of __pycache__
sys.path.insert(0, os.path.dirname(os.path.abspath(__file__)))
import addon_test_util as util  # noqa: E402


def import_bvh(path):
    result = util.import_bvh(path)
    if result != {"FINISHED"}:
        raise RuntimeError(f"{path}: Blender's BVH importer returned {result}")
    armatures = [o for o in bpy.context.scene.objects if o.type == "ARMATURE"]
    if len(armatures) != 1:
        raise RuntimeError(f"{path}: expected one armature, found {len(armatures)}")
    return armatures[0]


def main():
    args = sys.argv[sys.argv.index("--") + 1:]
    if len(args) != 2:
        raise SystemExit("usage: blender -b -P test_bvh_in_blender.py -- FILE.bvh POSITIONS.json")
    bvh_path, json_path = args
    with open(json_path) as f:
        reference = json.load(f)

    for obj in list(bpy.data.objects):
        bpy.data.objects.remove(obj)
    arm = import_bvh(bvh_path)
    bones = [b.name for b in arm.data.bones]
    assert len(bones) == 22, f"expected 22 bones, found {len(bones)}: {bones}"
    assert sorted(bones) == sorted(reference["joints"]), f"bone names differ: {bones}"

    action = arm.animation_data.action
    first, last = action.frame_range
    frames = int(round(last - first)) + 1
    assert frames == reference["frames"], f"action has {frames} frames, the file has {reference['frames']}"

    scene = bpy.context.scene
    worst = 0.0
    checked = 0
    step = max(1, reference["frames"] // 12)
    for t in list(range(0, reference["frames"], step)) + [reference["frames"] - 1]:
        scene.frame_set(int(first) + t)
        for j, name in enumerate(reference["joints"]):
            head = arm.matrix_world @ arm.pose.bones[name].head
            x, y, z = reference["positions"][t][j]
            expected = (x, -z, y)
            err = max(abs(head[k] - expected[k]) for k in range(3))
            worst = max(worst, err)
            checked += 1
            assert err < 0.01, f"frame {t} joint {name}: Blender {tuple(head)} vs reader {expected} ({err:.4f} m)"
    print(f"BVH in Blender: {len(bones)} bones, {frames} frames, {checked} joint positions within "
          f"{worst * 1000:.2f} mm of the project's reader")


if __name__ == "__main__":
    main()

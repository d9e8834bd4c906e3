"""Opens FBX and glTF files written by the project in Blender's own importers
and checks every agent's bones against the rig's forward kinematics.

    blender -b --factory-startup --python-exit-code 1 -P test_export_in_blender.py -- EXPECTED.json FILE...

EXPECTED.json is what the `export_fixture` program writes beside the files:
fps, and per agent its name, bone names and bone world positions per frame
(metres, Y up). Each FILE (.fbx, .glb or .gltf) is imported into an empty
scene; checks: one armature per agent, named after it, with the agent's
bones; its action spans the agent's frames; and at every 6th frame and the
last, `matrix_world @ pose_bone.head` is within 1 cm of the expected position
(Blender is Z up: a Y-up point (x, y, z) is (x, -z, y) in Blender, whatever
axes or units the file declares). Exits non-zero when any file fails.
"""
import json
import os
import sys

import bpy


def empty_scene(fps):
    bpy.ops.wm.read_factory_settings(use_empty=True)
    scene = bpy.context.scene
    # The glTF importer turns seconds into frames at the scene's rate; the FBX
    # importer sets the rate from the file.
    scene.render.fps = round(fps)
    scene.render.fps_base = round(fps) / fps
    return scene


def import_file(path):
    ext = os.path.splitext(path)[1].lower()
    if ext == ".fbx":
        result = bpy.ops.import_scene.fbx(filepath=path)
    elif ext in (".glb", ".gltf"):
        result = bpy.ops.import_scene.gltf(filepath=path)
    else:
        raise RuntimeError(f"{path}: not an FBX or glTF file")
    if result != {"FINISHED"}:
        raise RuntimeError(f"{path}: Blender's importer returned {result}")


def check_file(path, expected):
    scene = empty_scene(expected["fps"])
    import_file(path)
    armatures = {o.name: o for o in scene.objects if o.type == "ARMATURE"}
    names = [a["name"] for a in expected["agents"]]
    if sorted(armatures) != sorted(names):
        raise AssertionError(f"{path}: armatures {sorted(armatures)}, expected {sorted(names)}")
    worst, worst_at, checked = 0.0, "", 0
    for agent in expected["agents"]:
        arm = armatures[agent["name"]]
        bones = sorted(b.name for b in arm.data.bones)
        if bones != sorted(agent["bones"]):
            raise AssertionError(f"{path}: {agent['name']} has bones {bones}")
        if not arm.animation_data or not arm.animation_data.action:
            raise AssertionError(f"{path}: {agent['name']} has no action")
        first, last = arm.animation_data.action.frame_range
        frames = len(agent["positions"])
        if int(round(last - first)) + 1 != frames:
            raise AssertionError(f"{path}: {agent['name']}'s action spans {first}..{last}, expected {frames} frames")
        for t in sorted(set(range(0, frames, 6)) | {frames - 1}):
            scene.frame_set(int(round(first)) + t)
            for name, (x, y, z) in zip(agent["bones"], agent["positions"][t]):
                head = arm.matrix_world @ arm.pose.bones[name].head
                want = (x, -z, y)
                err = max(abs(head[k] - want[k]) for k in range(3))
                checked += 1
                if err > worst:
                    worst, worst_at = err, f"{name} at frame {t}: Blender {tuple(round(v, 4) for v in head)} vs {want}"
    return worst, worst_at, checked


def main():
    args = sys.argv[sys.argv.index("--") + 1:] if "--" in sys.argv else []
    if len(args) < 2:
        raise SystemExit("usage: blender -b -P test_export_in_blender.py -- EXPECTED.json FILE...")
    with open(args[0]) as f:
        expected = json.load(f)
    failures = []
    for path in args[1:]:
        try:
            worst, worst_at, checked = check_file(path, expected)
        except Exception as e:  # report every file, then fail
            failures.append(f"{path}: {e}")
            print(f"FAIL {path}: {e}")
            continue
        status = "ok  " if worst < 0.01 else "FAIL"
        print(f"{status} {os.path.basename(path)}: {len(expected['agents'])} armatures, {checked} bone heads, "
              f"max error {worst * 1000:.3f} mm ({worst_at})")
        if worst >= 0.01:
            failures.append(f"{path}: {worst * 1000:.2f} mm at {worst_at}")
    if failures:
        print("export in Blender failed:\n  " + "\n  ".join(failures))
        sys.exit(1)
    print(f"export in Blender: {len(args) - 1} files within 1 cm")


if __name__ == "__main__":
    main()

"""The add-on's Export operator (the core's BVH, FBX and glTF writers) and
Blender's own importers reading the files back.

    blender -b --factory-startup --python-exit-code 1 -P test_addon_export.py -- BLENDER_ADDON_DIR OUT_DIR
    (env: UMF_MODEL, UMF_PYTHON_PATH)

Checks: a 2-agent generation exports to .fbx, .glb and .bvh (one per agent);
each file imported into an empty scene (FBX, glTF, BVH importers) has one
armature per agent whose bone heads at every 4th frame are within 1 cm of the
rig_animations FK (the motion the add-on keyed); the file written is of the
chosen format whatever the name's extension (fixed to match, also in the
file browser, which does not keep a stale name); exporting before anything
was generated, into a missing folder or onto a folder is a report. Through the command-line
backend as well: the BVH export returns one file per agent, and the panel's
bone map reaches the exporter (the Mixamo map on Blender's metarig is the
core's error, the Rigify map writes the file).
"""
import os
import sys

import addon_utils
import bpy

sys.dont_write_bytecode = True  # keep the source tree free of __pycache__
sys.path.insert(0, os.path.dirname(os.path.abspath(__file__)))
import addon_test_util as util  # noqa: E402


def imported_armatures():
    return [o for o in bpy.context.scene.objects if o.type == "ARMATURE"]


def check_import(label, importer, path, expected, fps, name_of):
    bpy.ops.wm.read_factory_settings(use_empty=True)
    scene = bpy.context.scene
    scene.render.fps = round(fps)
    scene.render.fps_base = round(fps) / fps
    result = importer(path)
    assert result == {"FINISHED"}, f"{label}: importer returned {result}"
    worst = 0.0
    arms = imported_armatures()
    for arm in arms:
        agent = name_of(arm)
        names, heads = expected[agent]
        first = int(round(arm.animation_data.action.frame_range[0]))
        span = arm.animation_data.action.frame_range
        assert int(round(span[1] - span[0])) + 1 == heads.shape[0], f"{label}: {arm.name} spans {tuple(span)}"
        err, where = util.max_head_error(arm, names, heads, frame_start=first, frames=range(0, heads.shape[0], 4))
        print(f"  {label} {arm.name}: max {err * 1000:.3f} mm ({where})")
        worst = max(worst, err)
    return arms, worst


def check_subprocess_backend(scene, out_dir):
    from umf_blender import export_ops, jobs, preferences  # noqa: PLC0415
    preferences.DefaultPreferences.backend = "SUBPROCESS"
    jobs.forget_engines()
    try:
        written = export_ops.export_last(bpy.context, os.path.join(out_dir, "cli.bvh"))
        expected = [os.path.join(out_dir, f"cli_agent_{i}.bvh") for i in (1, 2)]
        assert sorted(written) == expected, written
        assert all(os.path.isfile(p) for p in expected)

        addon_utils.enable("rigify", default_set=True, handle_error=None)
        bpy.ops.object.armature_human_metarig_add()
        scene.umf.target_rig = bpy.context.active_object
        scene.umf.bone_map = "mixamo"
        print("report:", util.expect_report(bpy.ops.umf.export, "unmapped", use_target_rig=True,
                                            filepath=os.path.join(out_dir, "cli_mixamo.fbx"), format="FBX"))
        assert not os.path.exists(os.path.join(out_dir, "cli_mixamo.fbx"))
        scene.umf.bone_map = "rigify"
        path = os.path.join(out_dir, "cli_metarig.fbx")
        assert bpy.ops.umf.export(filepath=path, format="FBX", use_target_rig=True) == {"FINISHED"}
        assert os.path.getsize(path) > 0
        print("subprocess backend: BVH per agent, the bone map honoured")
    finally:
        preferences.DefaultPreferences.backend = "AUTO"
        jobs.forget_engines()


def check_format_and_extension(out_dir):
    """The chosen format wins over the name's extension; a folder is no file name."""
    from umf_blender import export_ops  # noqa: PLC0415
    stem = os.path.join(out_dir, "chosen")
    assert bpy.ops.umf.export(filepath=stem + ".fbx", format="GLTF") == {"FINISHED"}
    assert not os.path.exists(stem + ".fbx")
    with open(stem + ".glb", "rb") as f:
        assert f.read(4) == b"glTF", "not a binary glTF"
    assert bpy.ops.umf.export(filepath=stem + ".gltf", format="GLTF") == {"FINISHED"}
    with open(stem + ".gltf") as f:
        assert '"asset"' in f.read(), "not a glTF JSON file"
    assert bpy.ops.umf.export(filepath=stem + ".glb", format="FBX") == {"FINISHED"}
    with open(stem + ".fbx", "rb") as f:
        assert f.read(18) == b"Kaydara FBX Binary", "not a binary FBX"
    # The file browser: a name follows a format picked there (check()), and none is remembered.
    browser = type("ExportProperties", (), {"filepath": stem + ".fbx", "format": "BVH"})()
    assert export_ops.UMF_OT_export.check(browser, bpy.context) and browser.filepath == stem + ".bvh"
    assert bpy.ops.umf.export.get_rna_type().properties["filepath"].is_skip_save
    folder = util.ensure_dir(os.path.join(out_dir, "folder.fbx"))
    for path in (out_dir, out_dir + os.sep, folder):
        print("report:", util.expect_report(bpy.ops.umf.export, "folder", filepath=path, format="FBX"))
    assert not os.path.exists(out_dir + ".fbx") and os.listdir(folder) == []


def main():
    addon_root, out_dir = util.script_args()[:2]
    util.ensure_dir(out_dir)
    util.load_addon_from_source(addon_root)
    from umf_blender import engine, rig_math  # noqa: PLC0415
    umf = engine.import_module()
    scene = bpy.context.scene

    print("report:", util.expect_report(bpy.ops.umf.export, "generate", filepath=os.path.join(out_dir, "x.fbx")))
    util.set_generation(scene, prompt="two people shake hands", agents=2, seconds=2.5, seed=4, quality="FAST")
    assert bpy.ops.umf.generate() == {"FINISHED"}
    print("report:", util.expect_report(bpy.ops.umf.export, "does not exist",
                                        filepath=os.path.join(out_dir, "missing", "x.fbx")))
    files = {}
    for fmt, name in (("FBX", "scene.fbx"), ("GLTF", "scene.glb"), ("BVH", "scene.bvh")):
        path = os.path.join(out_dir, name)
        assert bpy.ops.umf.export(filepath=path, format=fmt) == {"FINISHED"}
        files[fmt] = path
    bvh_files = [os.path.join(out_dir, f"scene_agent_{i}.bvh") for i in (1, 2)]
    assert all(os.path.isfile(p) for p in [files["FBX"], files["GLTF"], *bvh_files])
    check_format_and_extension(out_dir)
    check_subprocess_backend(scene, out_dir)

    core_scene = umf.Scene.from_json(bpy.data.collections[scene.umf.last_collection]["umf_scene_json"])
    fps = core_scene.fps
    expected = {a["name"]: (a["bone_names"], rig_math.to_z_up(rig_math.animation_world_positions(a)))
                for a in umf.rig_animations(core_scene)}

    worst = 0.0
    arms, err = check_import("FBX", lambda p: bpy.ops.import_scene.fbx(filepath=p), files["FBX"], expected, fps,
                             lambda arm: arm.name)
    assert len(arms) == 2
    worst = max(worst, err)
    arms, err = check_import("glTF", lambda p: bpy.ops.import_scene.gltf(filepath=p), files["GLTF"], expected, fps,
                             lambda arm: arm.name)
    assert len(arms) == 2
    worst = max(worst, err)
    for i, path in enumerate(bvh_files, start=1):
        arms, err = check_import("BVH", util.import_bvh, path, expected, fps, lambda arm, i=i: f"agent_{i}")
        assert len(arms) == 1
        worst = max(worst, err)
    print(f"RESULT exported files re-imported: max bone head error {worst * 1000:.3f} mm")
    assert worst < 0.01
    print("add-on export: all checks passed")


main()

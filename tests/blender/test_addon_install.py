"""The add-on as a user gets it: installed from umf_blender.zip with
Blender's add-on installer, enabled, used, disabled.

    BLENDER_USER_SCRIPTS=DIR blender -b --factory-startup --python-exit-code 1 \
        -P test_addon_install.py -- umf_blender.zip MODEL.umf

Checks: install + enable register the operators, panel and scene settings;
the compiled module is the one bundled under umf_blender/lib/umf/; with the
model set in the preferences, Generate (synchronous in -b) makes 3 keyed
armatures whose bone heads follow the module's FK within 1 cm; bad inputs
are reports; disable unregisters everything, and enable/disable again works.
"""
import os
import sys

import addon_utils
import bpy

sys.dont_write_bytecode = True  # keep the source tree free of __pycache__
sys.path.insert(0, os.path.dirname(os.path.abspath(__file__)))
import addon_test_util as util  # noqa: E402

MODULE = "umf_blender"


def registered():
    return hasattr(bpy.types, "UMF_OT_generate") and hasattr(bpy.types.Scene, "umf")


def main():
    zip_path, model = util.script_args()[:2]
    assert os.path.isfile(zip_path), zip_path
    assert not registered()
    assert bpy.ops.preferences.addon_install(filepath=zip_path, overwrite=True) == {"FINISHED"}
    assert bpy.ops.preferences.addon_enable(module=MODULE) == {"FINISHED"}
    assert registered() and hasattr(bpy.types, "UMF_PT_generate")
    addon = bpy.context.preferences.addons[MODULE]
    installed_dir = os.path.dirname(sys.modules[MODULE].__file__)
    print("installed at", installed_dir)
    assert os.path.isfile(os.path.join(installed_dir, "lib", "umf", "__init__.py"))

    from umf_blender import engine  # noqa: PLC0415
    umf = engine.import_module()
    assert umf is not None and os.path.dirname(umf.__file__).startswith(installed_dir), umf
    print("umf module from", umf.__file__)

    addon.preferences.model_path = model
    addon.preferences.threads = 2
    scene = bpy.context.scene
    util.set_generation(scene, agents=3, seconds=2.5, seed=2, quality="FAST")
    assert bpy.ops.umf.generate() == {"FINISHED"}
    collection = bpy.data.collections[scene.umf.last_collection]
    armatures = sorted((o for o in collection.objects if o.type == "ARMATURE"), key=lambda o: o["umf_agent"])
    assert len(armatures) == 3
    _, expected = util.expected_heads(umf, model, scene.umf, engine.QUALITY_PRESETS["FAST"])
    worst = 0.0
    for arm in armatures:
        names, heads = expected[arm["umf_agent"]]
        err, where = util.max_head_error(arm, names, heads, frames=range(0, heads.shape[0], 3))
        worst = max(worst, err)
    print(f"RESULT installed add-on: max bone head error {worst * 1000:.3f} mm")
    assert worst < 0.01

    scene.umf.prompt = ""
    print("report:", util.expect_report(bpy.ops.umf.generate, "prompt"))
    scene.umf.prompt = "a person walks"
    addon.preferences.model_path = "/nonexistent/model.umf"
    print("report:", util.expect_report(bpy.ops.umf.generate, "/nonexistent/model.umf"))

    assert bpy.ops.preferences.addon_disable(module=MODULE) == {"FINISHED"}
    assert not registered() and not hasattr(bpy.types, "UMF_PT_generate")
    # Registering again after a clean unregister.
    addon_utils.enable(MODULE, default_set=True)
    assert registered()
    addon_utils.disable(MODULE, default_set=True)
    assert not registered()
    print("add-on install: all checks passed")


main()

"""Shared helpers of the add-on's Blender tests (imported by the test scripts
run with `blender -b --factory-startup --python-exit-code 1 -P ...`)."""
import builtins
import os
import sys

import bpy
import numpy as np


def script_args():
    return sys.argv[sys.argv.index("--") + 1:] if "--" in sys.argv else []


def load_addon_from_source(addon_root):
    """The add-on package from the source tree, registered by hand (not through
    the add-on manager, so its preferences are the defaults)."""
    if addon_root not in sys.path:
        sys.path.insert(0, addon_root)
    import umf_blender  # noqa: PLC0415
    umf_blender.register()
    return umf_blender


def set_generation(scene, prompt="two people walk together", agents=3, seconds=3.0, seed=5, quality="FAST"):
    s = scene.umf
    s.prompt, s.agents, s.seconds, s.seed, s.quality = prompt, agents, seconds, seed, quality
    s.guidance = 3.0


def expected_heads(umf_module, model, settings, quality_steps):
    """What the armatures must show: FK of the module's rig_animations for the
    same request, converted to Blender's Z up. {agent name: [T, B, 3]}, bone names."""
    from umf_blender import rig_math  # noqa: PLC0415
    pflow, sflow = quality_steps
    scene = umf_module.Generator(model).generate(settings.prompt, agents=settings.agents, seconds=settings.seconds,
                                                 seed=settings.seed, pflow_steps=pflow, sflow_steps=sflow,
                                                 guidance=settings.guidance)
    out = {}
    for anim in umf_module.rig_animations(scene):
        out[anim["name"]] = (anim["bone_names"], rig_math.to_z_up(rig_math.animation_world_positions(anim)))
    return scene, out


def max_head_error(obj, bone_names, expected, frame_start=1, frames=None):
    """Largest |Blender bone head - expected| over every frame and bone (metres)."""
    scene = bpy.context.scene
    worst, where = 0.0, ""
    count = expected.shape[0]
    for t in frames if frames is not None else range(count):
        scene.frame_set(frame_start + t)
        mw = obj.matrix_world
        for b, name in enumerate(bone_names):
            # FBX and glTF files name bones "<agent>:<bone>" (names unique across armatures).
            pose_bone = obj.pose.bones.get(name) or obj.pose.bones[f"{obj.name}:{name}"]
            head = np.array(mw @ pose_bone.head)
            err = float(np.linalg.norm(head - expected[t, b]))
            if err > worst:
                worst, where = err, f"{obj.name}/{name} frame {t}"
    return worst, where


def import_bvh(path):
    """Blender 3.4's BVH importer opens with mode 'rU', which Python 3.11
    rejects: map it to 'r' for the import only."""
    real_open = builtins.open

    def open_without_u(file, mode="r", *args, **kwargs):
        if isinstance(mode, str) and "U" in mode:
            mode = mode.replace("U", "") or "r"
        return real_open(file, mode, *args, **kwargs)

    builtins.open = open_without_u
    try:
        return bpy.ops.import_anim.bvh(filepath=path, global_scale=1.0, frame_start=1, use_fps_scale=False,
                                       rotate_mode="NATIVE", axis_forward="-Z", axis_up="Y")
    finally:
        builtins.open = real_open


def expect_report(operator, message_part, **kwargs):
    """Runs an operator that must fail with an ERROR report (bpy.ops raises it
    as RuntimeError) whose text contains message_part; returns the text."""
    try:
        result = operator(**kwargs)
    except RuntimeError as e:
        text = str(e)
        if message_part.lower() not in text.lower():
            raise AssertionError(f"report {text!r} does not mention {message_part!r}") from e
        return text
    raise AssertionError(f"expected an error report mentioning {message_part!r}, got {result}")


def ensure_dir(path):
    os.makedirs(path, exist_ok=True)
    return path

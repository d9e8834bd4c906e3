"""Unified Motion Flow: text to motion for N people, on the CPU.

    import umf
    gen = umf.Generator("model.umf")          # None: umf.default_model_path()
    scene = gen.generate("two people shake hands", agents=2, seconds=4, seed=1)
    scene.positions                           # float32 [agents, frames, 22, 3], Y up, metres
    umf.export_scene(scene, "out.fbx")        # or .bvh / .gltf / .glb / .json
    anims = umf.rig_animations(scene)         # per agent: rest pose + local rotations

Errors: umf.DataError (an OSError: a file is missing, unreadable or not in its
format), umf.InvalidArgument (a ValueError: bad arguments), umf.Cancelled
(generation stopped by a CancelToken or a progress callback). All three derive
from umf.Error; the message is the C++ core's.
"""
from ._umf import (
    JOINT_NAMES,
    PARENTS,
    CancelToken,
    Cancelled,
    DataError,
    Error,
    Generator,
    InvalidArgument,
    Scene,
    bone_map_presets,
    default_model_path,
    detect_bone_map,
    export_scene,
    motion_quality,
    read_rig,
    read_scene_json,
    rig_animations,
    validate_rig_json,
    write_scene_json,
)

__all__ = [
    "JOINT_NAMES",
    "PARENTS",
    "CancelToken",
    "Cancelled",
    "DataError",
    "Error",
    "Generator",
    "InvalidArgument",
    "Scene",
    "bone_map_presets",
    "default_model_path",
    "detect_bone_map",
    "export_scene",
    "motion_quality",
    "read_rig",
    "read_scene_json",
    "rig_animations",
    "validate_rig_json",
    "write_scene_json",
]

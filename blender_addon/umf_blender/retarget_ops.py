"""Retargeting a generated agent onto the user's own armature: its rest pose
goes to the core as rig JSON (Y up, metres), the core maps and retargets, and
the result is baked onto the armature as a new action."""
import bpy
import numpy as np
from mathutils import Matrix

from . import build_scene, engine, jobs, preferences, rig_math

# Blender (Z up) -> core (Y up): (x, y, z) -> (x, z, -y).
Z_UP_TO_Y_UP = Matrix(((1, 0, 0, 0), (0, 0, 1, 0), (0, -1, 0, 0), (0, 0, 0, 1)))


def parents_first(bones):
    order, seen = [], set()

    def visit(bone):
        if bone.name in seen:
            return
        if bone.parent is not None:
            visit(bone.parent)
        seen.add(bone.name)
        order.append(bone)

    for bone in bones:
        visit(bone)
    return order


def armature_rig_json(obj):
    """The armature's rest pose in the core's rig JSON. Several root bones get
    the armature object as their common root (the core wants one root)."""
    bones = parents_first(obj.data.bones)
    if not bones:
        raise engine.EngineError(f"Armature '{obj.name}' has no bones")
    roots = [b for b in bones if b.parent is None]
    synthetic_root = obj.name if len(roots) > 1 else None
    if synthetic_root is not None and synthetic_root in obj.data.bones:
        synthetic_root = synthetic_root + "_root"
    # Rotation and location of the object only: bone frames stay orthonormal.
    object_frame = Matrix.LocRotScale(obj.matrix_world.to_translation(), obj.matrix_world.to_quaternion(), None)
    entries, world = [], {}
    if synthetic_root is not None:
        world[None] = Z_UP_TO_Y_UP @ object_frame
        entries.append(transform_entry(synthetic_root, None, world[None]))
    for bone in bones:
        m = Z_UP_TO_Y_UP @ object_frame @ bone.matrix_local
        world[bone.name] = m
        parent_world = world[bone.parent.name] if bone.parent is not None else world.get(None)
        local = m if parent_world is None else parent_world.inverted() @ m
        parent = bone.parent.name if bone.parent is not None else synthetic_root
        entries.append(transform_entry(bone.name, parent, local))
    return {"format": "umf-rig", "version": 1, "units": "metres", "up": "+Y", "source": obj.name, "bones": entries}


def transform_entry(name, parent, local):
    t = local.to_translation()
    q = local.to_quaternion().normalized()
    return {"name": name, "parent": parent, "translation": [t.x, t.y, t.z], "rotation": [q.w, q.x, q.y, q.z]}


def bake_onto_armature(obj, anim, frame_start=1):
    """Keys the retargeted animation on obj's pose bones as a new action."""
    names = list(anim["bone_names"])
    roots = [i for i, n in enumerate(names) if n in obj.data.bones and obj.data.bones[n].parent is None]
    basis, location = rig_math.pose_basis_on_rig(anim, roots)
    frames = frame_start + np.arange(basis.shape[0], dtype=np.float32)
    action = build_scene.mark_created(bpy.data.actions.new(f"{obj.name}_umf_{anim['name']}"))
    obj.animation_data_create()
    previous = obj.animation_data.action
    obj.animation_data.action = action
    build_scene.remove_if_unused(previous, bpy.data.actions)  # an earlier bake's, not the user's own action
    for b, name in enumerate(names):
        pose_bone = obj.pose.bones.get(name)
        if pose_bone is None:
            continue  # the synthetic root
        pose_bone.rotation_mode = "QUATERNION"
        path = pose_bone.path_from_id()
        build_scene.key_curves(action, path + ".rotation_quaternion", name, basis[:, b, :], frames)
        if b in roots:
            build_scene.key_curves(action, path + ".location", name, location[:, b, :], frames)
    return action


def last_scene_json(context):
    s = context.scene.umf
    collection = bpy.data.collections.get(s.last_collection) if s.last_collection else None
    if collection is None or build_scene.COLLECTION_PROP not in collection:
        raise engine.EngineError("Nothing generated yet: generate a scene first")
    return collection[build_scene.COLLECTION_PROP]


def retarget_last(context, target, bone_map="auto", agent_index=0):
    """The last generation's agent `agent_index` retargeted and baked onto `target`; returns the action."""
    if target is None or target.type != "ARMATURE":
        raise engine.EngineError("Choose an armature to retarget onto")
    eng = jobs.get_engine(preferences.get(context))
    scene = engine.scene_from_json_text(eng, last_scene_json(context))
    if not 0 <= agent_index < scene.num_agents:
        raise engine.EngineError(f"Agent {agent_index + 1} does not exist: the scene has {scene.num_agents}")
    animations = eng.animations(scene, rig=armature_rig_json(target), bone_map=bone_map)
    action = bake_onto_armature(target, animations[agent_index])
    build_scene.set_frame_range(context.scene, float(animations[agent_index]["fps"]),
                                len(animations[agent_index]["rotations"]))
    return action


class UMF_OT_retarget(bpy.types.Operator):
    bl_idname = "umf.retarget"
    bl_label = "Retarget"
    bl_description = "Bake the chosen generated agent onto the target armature (or the active one)"
    bl_options = {"REGISTER", "UNDO"}

    def execute(self, context):
        s = context.scene.umf
        target = s.target_rig or (context.active_object if context.active_object is not None
                                  and context.active_object.type == "ARMATURE" else None)
        try:
            action = retarget_last(context, target, s.bone_map, s.retarget_agent - 1)
        except engine.EngineError as e:
            self.report({"ERROR"}, str(e))
            return {"CANCELLED"}
        self.report({"INFO"}, f"Baked '{action.name}' onto {target.name}")
        return {"FINISHED"}


classes = (UMF_OT_retarget,)

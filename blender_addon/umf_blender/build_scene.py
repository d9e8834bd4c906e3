"""Armatures, body meshes and keyframes from rig animation dicts (what
umf.rig_animations returns): one armature per agent in one new collection per
generation. Main thread only (bpy.data)."""
import colorsys

import bpy
import numpy as np
from mathutils import Quaternion, Vector

from . import rig_math

COLLECTION_PROP = "umf_scene_json"  # the generated scene's JSON, for export and retargeting later
CREATED_PROP = "umf_created"  # on materials and actions the add-on made: only these are removed once unused
MIN_BONE_LENGTH = 0.03


def agent_colour(index, count):
    """Distinct, saturated colours spread round the hue circle."""
    r, g, b = colorsys.hsv_to_rgb((index / max(count, 1) + 0.58) % 1.0, 0.65, 0.9)
    return (r, g, b, 1.0)


# --- rest pose and bone frames ---------------------------------------------
def bone_layout(anim):
    """Per bone: rest head (core frame), alignment A (quaternion turning the
    bone's rest frame so that its +Y axis points at its main child: Blender
    bones point along +Y) and length. The main child is the one continuing the
    incoming direction (for the root: up), so the spine beats the hips and the
    neck beats the collars; leaves continue their parent's direction."""
    rest_t, rest_r = (np.asarray(anim["rest_translations"], float), np.asarray(anim["rest_rotations"], float))
    parents = list(anim["parents"])
    heads, rots = rig_math.world_transforms(parents, rest_t, rest_r)
    count = len(parents)
    children = [[] for _ in range(count)]
    for b, p in enumerate(parents):
        if p >= 0:
            children[p].append(b)
    directions = np.zeros((count, 3))
    lengths = np.zeros(count)
    for b in range(count):  # parents first, so a leaf can continue its parent
        p = parents[b]
        incoming = heads[b] - heads[p] if p >= 0 else np.array([0.0, 1.0, 0.0])
        if np.linalg.norm(incoming) < 1e-6:
            incoming = directions[p] if p >= 0 else np.array([0.0, 1.0, 0.0])
        incoming = incoming / np.linalg.norm(incoming)
        best, best_dot = None, -2.0
        for c in children[b]:
            offset = heads[c] - heads[b]
            if np.linalg.norm(offset) < 1e-4:
                continue
            d = float(np.dot(offset / np.linalg.norm(offset), incoming))
            if d > best_dot:
                best, best_dot = c, d
        if best is not None:
            offset = heads[best] - heads[b]
            directions[b] = offset / np.linalg.norm(offset)
            lengths[b] = np.linalg.norm(offset)
        else:
            directions[b] = incoming
            lengths[b] = max(0.5 * (lengths[p] if p >= 0 else 0.1), MIN_BONE_LENGTH)
        lengths[b] = max(lengths[b], MIN_BONE_LENGTH)
    alignments = np.zeros((count, 4))
    for b in range(count):
        local_direction = rig_math.qrot(rig_math.qconj(rots[b]), directions[b])
        alignments[b] = rig_math.shortest_arc([0.0, 1.0, 0.0], local_direction / np.linalg.norm(local_direction))
    return heads, rots, alignments, lengths


def rest_matrix(head, rotation, alignment):
    """The Blender bone's armature-space rest matrix: Z-up of (head, rotation * A)."""
    q = rig_math.qmul(rig_math.Y_UP_TO_Z_UP, rig_math.qmul(rotation, alignment))
    m = Quaternion(q).to_matrix().to_4x4()
    m.translation = Vector(rig_math.to_z_up(head))
    return m


# --- objects ---------------------------------------------------------------
def new_collection(name, parent=None):
    collection = bpy.data.collections.new(name)
    (parent or bpy.context.scene.collection).children.link(collection)
    return collection


def mark_created(datablock):
    datablock[CREATED_PROP] = True
    return datablock


def remove_if_unused(datablock, blend_data_collection):
    """Removes a material or action the add-on made once nothing uses it; the user's own stay."""
    if datablock is not None and datablock.users == 0 and datablock.get(CREATED_PROP):
        blend_data_collection.remove(datablock)


def remove_collection(collection):
    """The collection with its objects and their armature, mesh, material and action data."""
    for obj in list(collection.objects):
        data = obj.data
        action = obj.animation_data.action if obj.animation_data else None
        materials = list(data.materials) if isinstance(data, bpy.types.Mesh) else []
        bpy.data.objects.remove(obj, do_unlink=True)
        remove_if_unused(action, bpy.data.actions)
        if data is not None and data.users == 0:
            if isinstance(data, bpy.types.Armature):
                bpy.data.armatures.remove(data)
            elif isinstance(data, bpy.types.Mesh):
                bpy.data.meshes.remove(data)
        for material in materials:
            remove_if_unused(material, bpy.data.materials)
    bpy.data.collections.remove(collection)


def create_armature(name, anim, collection):
    """An armature with the animation's bones in their rest pose; returns (object, alignments, lengths)."""
    heads, rots, alignments, lengths = bone_layout(anim)
    data = bpy.data.armatures.new(name)
    data.display_type = "OCTAHEDRAL"
    obj = bpy.data.objects.new(name, data)
    collection.objects.link(obj)
    previous = bpy.context.view_layer.objects.active
    if previous is not None and previous.mode != "OBJECT":
        bpy.ops.object.mode_set(mode="OBJECT")  # edit mode on another object would block ours
    for o in bpy.context.view_layer.objects:
        o.select_set(False)
    bpy.context.view_layer.objects.active = obj
    bpy.ops.object.mode_set(mode="EDIT")
    edit_bones = []
    for b, bone_name in enumerate(anim["bone_names"]):
        eb = data.edit_bones.new(bone_name)
        eb.head = (0.0, 0.0, 0.0)
        eb.tail = (0.0, float(lengths[b]), 0.0)
        eb.matrix = rest_matrix(heads[b], rots[b], alignments[b])
        p = anim["parents"][b]
        if p >= 0:
            eb.parent = edit_bones[p]
        edit_bones.append(eb)
    bpy.ops.object.mode_set(mode="OBJECT")
    bpy.context.view_layer.objects.active = previous
    return obj, alignments, lengths


def body_mesh(name, armature, anim, lengths, colour, collection):
    """A low-poly body: one capped cylinder per bone, each bound to its bone with
    weight 1 and deformed by an Armature modifier (so it follows the keys)."""
    sides = 8
    angles = np.linspace(0.0, 2.0 * np.pi, sides, endpoint=False)
    verts, faces, groups = [], [], []
    bones = armature.data.bones
    for b, bone_name in enumerate(anim["bone_names"]):
        bone = bones[bone_name]
        length = float(lengths[b])
        name_lower = bone_name.lower()
        radius = 0.1 if "head" in name_lower else 0.07 if b == 0 or "spine" in name_lower else 0.045
        if "wrist" in name_lower or "hand" in name_lower or "foot" in name_lower or "toe" in name_lower:
            radius = 0.035
        start = len(verts)
        m = bone.matrix_local
        for y in (0.0, length):
            for a in angles:
                verts.append(tuple(m @ Vector((radius * np.cos(a), y, radius * np.sin(a)))))
        for i in range(sides):
            j = (i + 1) % sides
            faces.append((start + i, start + j, start + sides + j, start + sides + i))
        faces.append(tuple(start + i for i in reversed(range(sides))))
        faces.append(tuple(start + sides + i for i in range(sides)))
        groups.append((bone_name, list(range(start, start + 2 * sides))))
    mesh = bpy.data.meshes.new(name)
    mesh.from_pydata(verts, [], faces)
    mesh.update()
    material = mark_created(bpy.data.materials.new(name))
    material.diffuse_color = colour
    material.use_nodes = True
    bsdf = material.node_tree.nodes.get("Principled BSDF")
    if bsdf is not None:
        bsdf.inputs["Base Color"].default_value = colour
    mesh.materials.append(material)
    obj = bpy.data.objects.new(name, mesh)
    collection.objects.link(obj)
    for bone_name, indices in groups:
        obj.vertex_groups.new(name=bone_name).add(indices, 1.0, "REPLACE")
    obj.parent = armature
    modifier = obj.modifiers.new("Armature", "ARMATURE")
    modifier.object = armature
    return obj


# --- keyframes ---------------------------------------------------------------
def key_curves(action, data_path, group, values, frames):
    """values [T, C]: one F-curve per column, keys laid in one foreach_set each
    (tens of times faster than keyframe_insert)."""
    count = len(frames)
    co = np.empty((count, 2), dtype=np.float32)
    co[:, 0] = frames
    for index in range(values.shape[1]):
        fc = action.fcurves.new(data_path, index=index, action_group=group)
        fc.keyframe_points.add(count)
        co[:, 1] = values[:, index]
        fc.keyframe_points.foreach_set("co", co.ravel())
        fc.keyframe_points.foreach_set("interpolation", np.full(count, 1, dtype=np.int32))  # LINEAR
        fc.update()


def key_animation(obj, anim, alignments, frame_start=1, action_name=None, root_location=True):
    """Lays the animation's keys on obj's pose bones (rotation_quaternion on every
    bone, location on bone 0) as one new action; returns the action."""
    basis, location = rig_math.pose_basis(anim, alignments)
    frames = frame_start + np.arange(basis.shape[0], dtype=np.float32)
    action = mark_created(bpy.data.actions.new(action_name or obj.name + "_action"))
    obj.animation_data_create()
    obj.animation_data.action = action
    for b, bone_name in enumerate(anim["bone_names"]):
        pose_bone = obj.pose.bones.get(bone_name)
        if pose_bone is None:
            continue
        pose_bone.rotation_mode = "QUATERNION"
        path = pose_bone.path_from_id()
        key_curves(action, path + ".rotation_quaternion", bone_name, basis[:, b, :], frames)
        if b == 0 and root_location:
            key_curves(action, path + ".location", bone_name, location, frames)
    return action


def set_frame_range(scene, fps, frames, frame_start=1):
    fps_int = max(1, int(round(fps)))
    scene.render.fps = fps_int
    scene.render.fps_base = fps_int / fps
    scene.frame_start = frame_start
    scene.frame_end = frame_start + frames - 1


def build(animations, name="UMF", prefix="UMF", scene_json="", replace=None, context_scene=None, with_mesh=True):
    """One armature (+ body mesh) per animation dict in a new collection named
    `name`, objects named "<prefix>_<agent>"; returns (collection, armatures)."""
    scene = context_scene or bpy.context.scene
    if replace is not None and replace.name in bpy.data.collections:
        remove_collection(replace)
    collection = new_collection(name, scene.collection)
    if scene_json:
        collection[COLLECTION_PROP] = scene_json
    armatures = []
    count = len(animations)
    for index, anim in enumerate(animations):
        agent = anim["name"]
        obj, alignments, lengths = create_armature(f"{prefix}_{agent}", anim, collection)
        obj["umf_agent"] = agent
        key_animation(obj, anim, alignments)
        if with_mesh:
            body_mesh(f"{prefix}_{agent}_body", obj, anim, lengths, agent_colour(index, count), collection)
        armatures.append(obj)
    if animations:
        set_frame_range(scene, float(animations[0]["fps"]), len(animations[0]["rotations"]))
    return collection, armatures


def bone_head_positions(obj, frame):
    """World positions (Blender, Z up) of every pose bone head at a frame, by name."""
    bpy.context.scene.frame_set(frame)
    mw = obj.matrix_world
    return {pb.name: mw @ pb.head for pb in obj.pose.bones}

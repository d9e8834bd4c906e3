"""Contact sheet of joint-position clips, rendered by headless Blender.

Reads one or more people from HumanML3D new_joints files (T x 22 x 3) or
InterHuman person files (T x 262, the first 66 values of a row are the 22
joint positions), builds a stick figure per person (a cylinder per bone, a
sphere for the head and a small "nose" sphere in front of it showing where the
body faces), and renders evenly spaced frames with Workbench into one PNG grid.

Left-side bones are red, right-side bones blue, the centre line grey; a second
person uses lighter shades. Feet joints turn green on frames where the foot is
in contact by the InterHuman rule (slow and low).

Usage:
  blender -b --factory-startup --python-exit-code 1 -P samples/render_contact_sheet.py -- \
      --npy FILE.npy [--npy FILE2.npy ...] --fps F --out sheet.png \
      [--frames 8] [--caption FILE.txt] [--view iso|front|side|back|top] [--size 320x240]
"""
import argparse
import math
import os
import sys
import tempfile

import bpy
import numpy as np
from mathutils import Vector

PARENTS = [-1, 0, 0, 0, 1, 2, 3, 4, 5, 6, 7, 8, 9, 9, 9, 12, 13, 14, 16, 17, 18, 19]
LEFT = {1, 4, 7, 10, 13, 16, 18, 20}
RIGHT = {2, 5, 8, 11, 14, 17, 19, 21}
HEAD = 15
FOOT_JOINTS = {7: 0.12, 10: 0.05, 8: 0.12, 11: 0.05}  # joint -> contact height (InterHuman rule)
PALETTE = [
    {"left": (0.85, 0.12, 0.10), "right": (0.10, 0.30, 0.90), "mid": (0.35, 0.35, 0.35)},
    {"left": (1.00, 0.55, 0.45), "right": (0.45, 0.75, 1.00), "mid": (0.70, 0.70, 0.70)},
]
CONTACT = (0.10, 0.85, 0.15)


def parse_args():
    argv = sys.argv[sys.argv.index("--") + 1:] if "--" in sys.argv else []
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("--npy", action="append", required=True, help="joint positions of one person (repeatable)")
    ap.add_argument("--fps", type=float, required=True)
    ap.add_argument("--out", required=True)
    ap.add_argument("--frames", type=int, default=8)
    ap.add_argument("--caption", help="caption file; its first line is printed with the sheet")
    ap.add_argument("--view", default="iso", choices=["iso", "front", "side", "back", "top"])
    ap.add_argument("--size", default="320x240")
    ap.add_argument("--columns", type=int, default=4)
    ap.add_argument("--fixed", action="store_true",
                    help="one camera placement for all frames (default: the camera follows the people at a fixed scale)")
    return ap.parse_args(argv)


def load_joints(path):
    a = np.load(path).astype(np.float64)
    if a.ndim == 3 and a.shape[1:] == (22, 3):
        j = a
    elif a.ndim == 2 and a.shape[1] >= 66:
        j = a[:, :66].reshape(-1, 22, 3)
    else:
        raise ValueError(f"{path}: shape {a.shape} is neither T x 22 x 3 nor T x 262")
    # The one place where the data's Y-up frame becomes Blender's Z-up frame:
    # a +90 degree rotation about X, (x, y, z) -> (x, -z, y). A proper
    # rotation, so the person's left (+X when facing +Z) stays on their left.
    return np.stack([j[..., 0], -j[..., 2], j[..., 1]], axis=-1)


def contacts(j, fps):
    """Per-frame, per-foot-joint contact by the InterHuman rule (velocity and height)."""
    out = {}
    scale = 30.0 / fps  # the velocity threshold is per frame at 30 fps
    for joint, h in FOOT_JOINTS.items():
        p = j[:, joint]
        v = np.zeros(len(p))
        v[1:] = np.sum((p[1:] - p[:-1]) ** 2, axis=1) * scale * scale
        v[0] = v[1] if len(p) > 1 else 0.0
        out[joint] = (v < 0.001) & (p[:, 2] < h)
    return out


def reset_scene():
    bpy.ops.wm.read_factory_settings(use_empty=True)
    return bpy.context.scene


def make_unit_meshes():
    bpy.ops.mesh.primitive_cylinder_add(vertices=10, radius=1.0, depth=1.0, location=(0, 0, 0))
    cyl = bpy.context.object
    cyl_mesh = cyl.data
    # Base at the origin, tip at +Z 1, so scale.z is the bone length.
    for v in cyl_mesh.vertices:
        v.co.z += 0.5
    bpy.data.objects.remove(cyl)
    bpy.ops.mesh.primitive_uv_sphere_add(segments=14, ring_count=8, radius=1.0, location=(0, 0, 0))
    sph = bpy.context.object
    sph_mesh = sph.data
    bpy.data.objects.remove(sph)
    return cyl_mesh, sph_mesh


def new_object(name, mesh, color):
    obj = bpy.data.objects.new(name, mesh)
    obj.color = (*color, 1.0)
    obj.rotation_mode = "QUATERNION"
    bpy.context.scene.collection.objects.link(obj)
    return obj


class Figure:
    def __init__(self, index, joints, fps, cyl, sph):
        self.j = joints
        self.contact = contacts(joints, fps)
        pal = PALETTE[min(index, len(PALETTE) - 1)]
        self.bones = []
        for child, parent in enumerate(PARENTS):
            if parent < 0:
                continue
            side = "left" if child in LEFT else "right" if child in RIGHT else "mid"
            radius = 0.028 if child not in (HEAD, 12) else 0.03
            obj = new_object(f"p{index}_bone{child}", cyl, pal[side])
            self.bones.append((obj, parent, child, radius))
        self.head = new_object(f"p{index}_head", sph, pal["mid"])
        self.nose = new_object(f"p{index}_nose", sph, (0.95, 0.8, 0.1))
        self.joint_balls = {}
        for joint in FOOT_JOINTS:
            self.joint_balls[joint] = new_object(f"p{index}_foot{joint}", sph, pal["left" if joint in LEFT else "right"])
        self.pal = pal

    def facing(self, f):
        p = self.j[f]
        across = (p[2] - p[1]) + (p[17] - p[16])  # right minus left
        up = np.array([0.0, 0.0, 1.0])
        fwd = np.cross(up, across)
        n = np.linalg.norm(fwd)
        return fwd / n if n > 1e-8 else np.array([0.0, -1.0, 0.0])

    def pose(self, f):
        p = self.j[f]
        for obj, parent, child, radius in self.bones:
            a, b = Vector(p[parent]), Vector(p[child])
            d = b - a
            length = max(d.length, 1e-4)
            obj.location = a
            obj.rotation_quaternion = Vector((0, 0, 1)).rotation_difference(d.normalized() if d.length > 1e-6 else Vector((0, 0, 1)))
            obj.scale = (radius, radius, length)
        head = Vector(p[HEAD])
        self.head.location = head
        self.head.scale = (0.1, 0.1, 0.1)
        self.nose.location = head + Vector(self.facing(f)) * 0.1
        self.nose.scale = (0.035, 0.035, 0.035)
        for joint, ball in self.joint_balls.items():
            ball.location = Vector(p[joint])
            ball.scale = (0.04, 0.04, 0.04)
            side = "left" if joint in LEFT else "right"
            ball.color = (*(CONTACT if self.contact[joint][f] else self.pal[side]), 1.0)


def setup_render(scene, width, height):
    scene.render.engine = "BLENDER_WORKBENCH"
    scene.render.resolution_x = width
    scene.render.resolution_y = height
    scene.render.resolution_percentage = 100
    scene.render.film_transparent = False
    scene.render.image_settings.file_format = "PNG"
    scene.render.image_settings.color_mode = "RGBA"
    scene.display_settings.display_device = "sRGB"
    scene.view_settings.view_transform = "Standard"
    shading = scene.display.shading
    shading.light = "STUDIO"
    shading.color_type = "OBJECT"
    shading.show_shadows = True
    shading.show_cavity = False
    scene.display.shadow_focus = 0.2
    world = bpy.data.worlds.new("world")
    world.color = (0.92, 0.92, 0.9)
    scene.world = world


def add_ground(all_points):
    xy = all_points.reshape(-1, 3)[:, :2]
    lo, hi = np.floor(xy.min(axis=0)) - 3.0, np.ceil(xy.max(axis=0)) + 3.0
    bpy.ops.mesh.primitive_plane_add(size=1.0, location=((lo[0] + hi[0]) / 2, (lo[1] + hi[1]) / 2, 0.0))
    plane = bpy.context.object
    plane.scale = (hi[0] - lo[0], hi[1] - lo[1], 1.0)
    plane.color = (0.78, 0.76, 0.70, 1.0)
    # A 1 m grid of thin lines so motion over the ground is visible.
    lines = []
    for x in np.arange(lo[0], hi[0] + 0.5):
        lines.append(((x, (lo[1] + hi[1]) / 2), (0.012, hi[1] - lo[1])))
    for y in np.arange(lo[1], hi[1] + 0.5):
        lines.append((((lo[0] + hi[0]) / 2, y), (hi[0] - lo[0], 0.012)))
    for (cx, cy), (sx, sy) in lines:
        bpy.ops.mesh.primitive_plane_add(size=1.0, location=(cx, cy, 0.001))
        ln = bpy.context.object
        ln.scale = (sx, sy, 1.0)
        ln.color = (0.6, 0.58, 0.52, 1.0)


def add_camera(scene, all_points, forward, view, aspect, follow):
    """Orthographic camera along a view direction. With follow, the scale fits
    the largest single frame and place_camera re-centres it on each frame;
    without, it frames every joint of every frame at once."""
    f = np.array([forward[0], forward[1], 0.0])
    f /= max(np.linalg.norm(f), 1e-8)
    left = np.array([-f[1], f[0], 0.0])  # the person's left (Z-up, right-handed)
    if view == "front":
        d = f
        elev = 0.15
    elif view == "back":
        d = -f
        elev = 0.15
    elif view == "side":
        d = -left  # from the person's right side
        elev = 0.1
    elif view == "top":
        d = f * 0.05
        elev = 1.0
    else:
        d = f * math.cos(0.6) - left * math.sin(0.6)  # front-right
        elev = 0.45
    d = d / max(np.linalg.norm(d), 1e-8)
    direction = np.array([d[0] * math.cos(math.atan(elev)), d[1] * math.cos(math.atan(elev)), math.sin(math.atan(elev))])
    direction /= np.linalg.norm(direction)  # from the target toward the camera
    cam_data = bpy.data.cameras.new("cam")
    cam_data.type = "ORTHO"
    cam = bpy.data.objects.new("cam", cam_data)
    scene.collection.objects.link(cam)
    scene.camera = cam
    back = Vector(direction.tolist())
    rot = (-back).to_track_quat("-Z", "Y")
    cam.rotation_mode = "QUATERNION"
    cam.rotation_quaternion = rot
    right = np.array((rot @ Vector((1, 0, 0)))[:])
    up = np.array((rot @ Vector((0, 1, 0)))[:])

    def fit(points):
        pts = points.reshape(-1, 3)
        pts = np.concatenate([pts, pts * np.array([1, 1, 0])])  # include the ground below the joints
        xs, ys = pts @ right, pts @ up
        center = right * (xs.min() + xs.max()) / 2 + up * (ys.min() + ys.max()) / 2
        w = (xs.max() - xs.min()) * 1.1 + 0.2
        h = (ys.max() - ys.min()) * 1.1 + 0.2
        return center, max(w, h * aspect)

    if follow:
        scale = max(fit(all_points[:, f])[1] for f in range(all_points.shape[1]))
    else:
        scale = fit(all_points)[1]
    cam_data.ortho_scale = scale
    cam_data.clip_end = 100.0

    def place(frame):
        center, _ = fit(all_points[:, frame] if follow else all_points)
        cam.location = Vector(center.tolist()) + back * 30.0

    place(0)
    return cam, place


def add_label(scene, cam, aspect):
    curve = bpy.data.curves.new("label", "FONT")
    curve.body = ""
    curve.size = 0.05
    label = bpy.data.objects.new("label", curve)
    label.color = (0.0, 0.0, 0.0, 1.0)
    scene.collection.objects.link(label)
    label.parent = cam
    scale = cam.data.ortho_scale
    # Top-left corner of the view, just in front of the camera.
    label.location = (-0.48 * scale, 0.48 * scale / aspect - 0.06 * scale, -1.0)
    curve.size = 0.06 * scale
    return curve


def read_png(path, width, height):
    img = bpy.data.images.load(path)
    px = np.empty(width * height * 4, dtype=np.float32)
    img.pixels.foreach_get(px)
    bpy.data.images.remove(img)
    return px.reshape(height, width, 4)  # bottom row first, as Blender stores it


def write_png(path, grid):
    h, w = grid.shape[:2]
    img = bpy.data.images.new("sheet", width=w, height=h, alpha=True)
    img.pixels.foreach_set(grid.astype(np.float32).ravel())
    img.filepath_raw = path
    img.file_format = "PNG"
    img.save()
    bpy.data.images.remove(img)


def main():
    args = parse_args()
    width, height = (int(v) for v in args.size.lower().split("x"))
    aspect = width / height
    people = [load_joints(p) for p in args.npy]
    T = min(len(j) for j in people)
    people = [j[:T] for j in people]
    scene = reset_scene()
    setup_render(scene, width, height)
    cyl, sph = make_unit_meshes()
    figures = [Figure(i, j, args.fps, cyl, sph) for i, j in enumerate(people)]
    all_points = np.stack(people)
    add_ground(all_points)
    cam, place_camera = add_camera(scene, all_points, figures[0].facing(0), args.view, aspect, not args.fixed)
    label = add_label(scene, cam, aspect)

    n = max(1, min(args.frames, T))
    frames = [int(round(i * (T - 1) / max(n - 1, 1))) for i in range(n)]
    cols = max(1, min(args.columns, n))
    rows = (n + cols - 1) // cols
    grid = np.ones((rows * height, cols * width, 4), dtype=np.float32)
    with tempfile.TemporaryDirectory() as tmp:
        for k, f in enumerate(frames):
            for fig in figures:
                fig.pose(f)
            place_camera(f)
            label.body = f"f{f}  {f / args.fps:.2f}s"
            path = os.path.join(tmp, f"frame_{k:03d}.png")
            scene.render.filepath = path
            bpy.ops.render.render(write_still=True)
            tile = read_png(path, width, height)
            r, c = divmod(k, cols)
            # Blender images are stored bottom row first: tile row 0 goes on top.
            y0 = (rows - 1 - r) * height
            grid[y0:y0 + height, c * width:(c + 1) * width] = tile
    os.makedirs(os.path.dirname(os.path.abspath(args.out)), exist_ok=True)
    write_png(os.path.abspath(args.out), grid)
    print(f"contact sheet: {args.out} ({T} frames at {args.fps:g} fps, showing {frames})")
    if args.caption:
        with open(args.caption, encoding="utf-8") as fh:
            first = fh.readline().strip()
        print(f"caption: {first}")
        with open(os.path.splitext(args.out)[0] + ".txt", "w", encoding="utf-8") as fh:
            fh.write(first + "\n")


if __name__ == "__main__":
    main()

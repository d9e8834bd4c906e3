"""Batch text-to-motion in headless Blender: one job per prompt line.

    blender -b --factory-startup --python-exit-code 1 -P samples/blender_batch.py -- \
        --prompts FILE --agents N --out DIR [--seconds S] [--seed N] [--quality fast|default|high] \
        [--render] [--export fbx,bvh,glb] [--model PATH] [--threads N]

For line i of FILE the job "<i>_<words>" generates the scene, builds one
armature and body per agent (the add-on's own modules), and writes what was
asked for (--render, --export or both; neither is an error) into DIR:
<job>.png (a Workbench still, 320x240, camera framing every agent over a
ground plane), <job>.fbx, <job>.glb, <job>.bvh (or one <job>_<agent>.bvh per
agent). Lines starting with '#' are comments. A bad line (blank, or one whose
generation fails) is reported and skipped; the exit code is 1 when any job
failed. Jobs whose outputs all exist are skipped, so an interrupted batch can
simply be run again. Bad arguments (no such prompts file, an output folder
that cannot be made) stop it before anything is written, with exit code 1.

The compiled `umf` module comes from the add-on's lib/ folder, from
$UMF_PYTHON_PATH (a build's python/ folder), from sys.path or from this
checkout's build/python (where scripts/build.sh builds it); else the `umf`
command line ($UMF_BIN or PATH) is used. --threads 0 (the default) uses every
core.
"""
import argparse
import math
import os
import re
import sys
import time

import bpy
from mathutils import Vector

sys.dont_write_bytecode = True  # the add-on is imported from the source tree: leave it clean
REPO_DIR = os.path.dirname(os.path.dirname(os.path.abspath(__file__)))
sys.path.insert(0, os.path.join(REPO_DIR, "blender_addon"))
# This checkout's build as the last resort: the add-on's lib/, $UMF_PYTHON_PATH and sys.path come first.
sys.path.append(os.path.join(REPO_DIR, "build", "python"))
from umf_blender import build_scene, engine, generate_ops, rig_math  # noqa: E402

EXPORT_EXTENSIONS = {"fbx": ".fbx", "bvh": ".bvh", "glb": ".glb", "gltf": ".glb"}


def fail(message):
    """One line and exit code 1 (no traceback) for what stops the whole batch."""
    print(f"batch: {message}")
    sys.exit(1)


def parse_args():
    argv = sys.argv[sys.argv.index("--") + 1:] if "--" in sys.argv else []
    p = argparse.ArgumentParser(prog="blender -b -P blender_batch.py --")
    p.add_argument("--prompts", required=True, help="text file, one prompt per line")
    p.add_argument("--agents", type=int, default=2)
    p.add_argument("--out", required=True, help="output folder")
    p.add_argument("--seconds", type=float, default=4.0)
    p.add_argument("--seed", type=int, default=0)
    p.add_argument("--quality", choices=["fast", "default", "high"], default="default")
    p.add_argument("--render", action="store_true", help="render a still per job")
    p.add_argument("--export", default="", help="comma-separated: fbx, bvh, glb")
    p.add_argument("--model", default="", help="model file (default: $UMF_MODEL or the default model)")
    p.add_argument("--threads", type=int, default=0, help="CPU threads for generation (default 0: all cores)")
    args = p.parse_args(argv)
    args.formats = [f.strip().lower() for f in args.export.split(",") if f.strip()]
    unknown = [f for f in args.formats if f not in EXPORT_EXTENSIONS]
    if unknown:
        p.error(f"unknown export format(s): {', '.join(unknown)} (use fbx, bvh, glb)")
    if not args.render and not args.formats:
        fail("nothing to write: give --render, --export fbx,bvh,glb or both")
    if args.threads < 0:
        fail(f"--threads must be 0 (all cores) or more, got {args.threads}")
    return args


def job_name(index, prompt):
    words = re.sub(r"[^a-z0-9]+", "_", prompt.lower()).strip("_")[:40] or "prompt"
    return f"{index:03d}_{words}"


def expected_outputs(out_dir, name, args):
    outputs = []
    if args.render:
        outputs.append(os.path.join(out_dir, name + ".png"))
    for fmt in args.formats:
        if fmt == "bvh" and args.agents > 1:
            outputs += [os.path.join(out_dir, f"{name}_agent_{i}.bvh") for i in range(1, args.agents + 1)]
        else:
            outputs.append(os.path.join(out_dir, name + EXPORT_EXTENSIONS[fmt]))
    return outputs


def setup_render(scene):
    scene.render.engine = "BLENDER_WORKBENCH"
    scene.render.resolution_x, scene.render.resolution_y = 320, 240
    scene.render.resolution_percentage = 100
    scene.render.image_settings.file_format = "PNG"
    scene.display.shading.light = "STUDIO"
    scene.display.shading.color_type = "MATERIAL"
    scene.display.shading.show_shadows = True
    world = scene.world or bpy.data.worlds.new("World")
    scene.world = world
    world.color = (0.05, 0.05, 0.07)


def frame_camera(scene, collection, points):
    """A ground plane under every agent and a camera seeing all of them (points: [..., 3], Z up)."""
    lo = points.reshape(-1, 3).min(axis=0)
    hi = points.reshape(-1, 3).max(axis=0)
    centre = Vector(((lo[0] + hi[0]) / 2, (lo[1] + hi[1]) / 2, (lo[2] + hi[2]) / 2))
    radius = max(0.5 * float(max(hi - lo)), 0.9)
    size = 2.5 * radius + 2.0
    mesh = bpy.data.meshes.new("ground")
    h = size / 2
    mesh.from_pydata([(centre.x - h, centre.y - h, 0), (centre.x + h, centre.y - h, 0),
                      (centre.x + h, centre.y + h, 0), (centre.x - h, centre.y + h, 0)], [], [(0, 1, 2, 3)])
    material = bpy.data.materials.new("ground")
    material.diffuse_color = (0.55, 0.55, 0.5, 1.0)
    mesh.materials.append(material)
    ground = bpy.data.objects.new("ground", mesh)
    collection.objects.link(ground)
    camera_data = bpy.data.cameras.new("camera")
    camera_data.lens = 35.0
    camera = bpy.data.objects.new("camera", camera_data)
    collection.objects.link(camera)
    # The people face -Y in Blender: look at them from the front, a little above.
    fov = 2.0 * math.atan(camera_data.sensor_width / (2.0 * camera_data.lens)) * 240 / 320
    distance = 1.3 * radius / math.tan(fov / 2.0) + radius
    direction = Vector((0.35, -1.0, 0.45)).normalized()
    camera.location = centre + direction * distance
    camera.rotation_euler = (-direction).to_track_quat("-Z", "Y").to_euler()
    scene.camera = camera


def run_job(eng, args, name, prompt, out_dir):
    request = engine.Request(prompt=prompt, agents=args.agents, seconds=args.seconds, seed=args.seed,
                             quality=args.quality.upper(), model_path=args.model, threads=args.threads)
    scene_handle = eng.generate(request)
    animations = eng.animations(scene_handle)
    scene = bpy.context.scene
    collection, _ = build_scene.build(animations, name=f"job {name}", prefix=name,
                                      scene_json=generate_ops.scene_json_text(scene_handle))
    try:
        if args.render:
            points = [rig_math.to_z_up(rig_math.animation_world_positions(a)) for a in animations]
            import numpy as np  # noqa: PLC0415
            frame_camera(scene, collection, np.concatenate([p.reshape(-1, 3) for p in points]))
            setup_render(scene)
            scene.frame_set(scene.frame_start + (scene.frame_end - scene.frame_start) // 2)
            scene.render.filepath = os.path.join(out_dir, name + ".png")
            bpy.ops.render.render(write_still=True)
        for fmt in args.formats:
            eng.export(scene_handle, os.path.join(out_dir, name + EXPORT_EXTENSIONS[fmt]))
    finally:
        build_scene.remove_collection(collection)


def main():
    args = parse_args()
    try:
        with open(args.prompts) as f:
            lines = f.read().splitlines()
    except OSError as e:
        fail(f"cannot read the prompts file {args.prompts}: {e.strerror}")
    try:
        eng = engine.Engine()
    except engine.EngineError as e:
        fail(str(e))
    # Created only once the arguments are known good.
    try:
        os.makedirs(args.out, exist_ok=True)
    except OSError as e:
        fail(f"cannot create the output folder {args.out}: {e.strerror}")
    if not bpy.data.filepath:
        # The factory scene's cube, light and camera would stand in the shot; a
        # .blend given on the command line is kept as the stage.
        bpy.ops.wm.read_factory_settings(use_empty=True)
    threads = f"{args.threads} threads" if args.threads else "all cores"
    print(f"batch: {len(lines)} lines, backend {eng.name}, {threads}")
    failed, done, skipped = [], 0, 0
    for index, line in enumerate(lines, start=1):
        prompt = line.strip()
        if line.lstrip().startswith("#"):
            continue
        if not prompt:
            print(f"batch: line {index}: FAILED: blank line, no prompt")
            failed.append(index)
            continue
        name = job_name(index, prompt)
        outputs = expected_outputs(args.out, name, args)
        if outputs and all(os.path.isfile(p) for p in outputs):
            print(f"batch: line {index}: skip {name} (outputs exist)")
            skipped += 1
            continue
        start = time.perf_counter()
        try:
            run_job(eng, args, name, prompt, args.out)
        except engine.EngineError as e:
            print(f"batch: line {index}: FAILED: {e}")
            failed.append(index)
            continue
        missing = [p for p in outputs if not os.path.isfile(p)]
        if missing:
            print(f"batch: line {index}: FAILED: not written: {', '.join(missing)}")
            failed.append(index)
            continue
        done += 1
        print(f"batch: line {index}: done {name} in {time.perf_counter() - start:.1f} s")
    print(f"batch: {done} done, {skipped} skipped, {len(failed)} failed"
          + (f" (lines {', '.join(map(str, failed))})" if failed else ""))
    if failed:
        sys.exit(1)


main()

"""The add-on's Generate operator in headless Blender (synchronous there).

    blender -b --factory-startup --python-exit-code 1 -P test_addon_generate.py -- BLENDER_ADDON_DIR OUT_DIR
    (env: UMF_MODEL = a model file, UMF_PYTHON_PATH = the build's python/ folder)

Checks: 3 agents give 3 keyed armatures (+ bodies) in one new collection,
named per agent, frame range set; every bone head at every frame within 1 cm
of the module's rig_animations FK for the same request (Y up -> Z up);
regenerating replaces the previous collection and removes the materials and
actions the add-on made for it, never the user's; bad inputs (empty prompt,
0 agents, agents above the model's maximum, a missing model) are reports
and create nothing; words the model does not know are a warning naming them
(the generation still happens); unregister removes everything. Measures
keyframing time for 10 agents x 300 frames and prompt-to-armatures time for
2 agents.
"""
import contextlib
import io
import os
import statistics
import sys
import time

import bpy
import numpy as np

sys.dont_write_bytecode = True  # keep the source tree free of __pycache__
sys.path.insert(0, os.path.dirname(os.path.abspath(__file__)))
import addon_test_util as util  # noqa: E402


def main():
    addon_root, out_dir = util.script_args()[:2]
    util.ensure_dir(out_dir)
    addon = util.load_addon_from_source(addon_root)
    from umf_blender import build_scene, engine  # noqa: PLC0415
    umf = engine.import_module()
    assert umf is not None, "the compiled umf module did not import (UMF_PYTHON_PATH?)"
    model = os.environ["UMF_MODEL"]
    scene = bpy.context.scene

    util.set_generation(scene, agents=3, seconds=3.0, seed=5, quality="FAST")
    result = bpy.ops.umf.generate()
    assert result == {"FINISHED"}, result
    collection = bpy.data.collections[scene.umf.last_collection]
    armatures = [o for o in collection.objects if o.type == "ARMATURE"]
    meshes = [o for o in collection.objects if o.type == "MESH"]
    assert len(armatures) == 3 and len(meshes) == 3, (armatures, meshes)
    assert sorted(a["umf_agent"] for a in armatures) == ["agent_1", "agent_2", "agent_3"]
    assert build_scene.COLLECTION_PROP in collection

    core_scene, expected = util.expected_heads(umf, model, scene.umf, engine.QUALITY_PRESETS["FAST"])
    frames = core_scene.num_frames
    assert scene.frame_start == 1 and scene.frame_end == frames, (scene.frame_start, scene.frame_end, frames)
    assert scene.render.fps == round(core_scene.fps)
    worst = 0.0
    for arm in armatures:
        action = arm.animation_data.action
        assert action is not None and len(action.fcurves) == 22 * 4 + 3, len(action.fcurves)
        assert all(len(fc.keyframe_points) == frames for fc in action.fcurves)
        names, heads = expected[arm["umf_agent"]]
        err, where = util.max_head_error(arm, names, heads)
        print(f"{arm.name}: max bone head error {err * 1000:.3f} mm ({where})")
        worst = max(worst, err)
        # Bones point at their main child: the thigh's tail sits on the knee at rest.
        thigh = arm.data.bones["left_hip"]
        knee = arm.data.bones["left_knee"]
        assert (thigh.tail_local - knee.head_local).length < 1e-3
    joint_error = 0.0
    for a, arm in enumerate(sorted(armatures, key=lambda o: o["umf_agent"])):
        joints = core_scene.positions[a]
        for t in range(0, frames, 5):
            scene.frame_set(1 + t)
            for j, name in enumerate(umf.JOINT_NAMES):
                x, y, z = joints[t, j]
                joint_error = max(joint_error, float(np.linalg.norm(
                    np.array(arm.matrix_world @ arm.pose.bones[name].head) - np.array([x, -z, y]))))
    print(f"RESULT max bone head error vs rig_animations FK: {worst * 1000:.3f} mm over 3 agents x {frames} frames")
    print(f"RESULT (info) max distance to the model's raw joints: {joint_error * 100:.2f} cm")
    assert worst < 0.01, f"bone heads off by {worst:.4f} m"

    # Regenerate: the previous collection goes, with the add-on's materials and actions (nothing left with
    # 0 users) but not the user's: one unused, one added to a generated body.
    old = collection.name
    unused = bpy.data.materials.new("user_unused")
    on_body = bpy.data.materials.new("user_on_body")
    meshes[0].data.materials.append(on_body)
    scene.umf.seed = 6
    assert bpy.ops.umf.generate() == {"FINISHED"}
    assert old not in bpy.data.collections and scene.umf.last_collection in bpy.data.collections
    assert unused.name in bpy.data.materials and on_body.name in bpy.data.materials
    bpy.data.materials.remove(unused)
    bpy.data.materials.remove(on_body)
    orphans = [d.name for d in (*bpy.data.materials, *bpy.data.actions, *bpy.data.meshes, *bpy.data.armatures)
               if d.users == 0]
    assert not orphans, f"regenerating left unused data: {orphans}"

    # Bad inputs: reports, nothing created.
    before = len(bpy.data.collections)
    scene.umf.prompt = "   "
    print("report:", util.expect_report(bpy.ops.umf.generate, "prompt"))
    scene.umf.prompt = "a person waves"
    scene.umf.agents = 0
    print("report:", util.expect_report(bpy.ops.umf.generate, "agents"))
    info = umf.Generator(model).info()
    if info["max_agents"] < 10:
        scene.umf.agents = info["max_agents"] + 1
        print("report:", util.expect_report(bpy.ops.umf.generate, "agents"))
    scene.umf.agents = 1
    os.environ["UMF_MODEL"] = os.path.join(out_dir, "no_such_model.umf")
    print("report:", util.expect_report(bpy.ops.umf.generate, "no_such_model.umf"))
    os.environ["UMF_MODEL"] = model
    assert len(bpy.data.collections) == before

    check_unknown_words(scene, umf, model)
    check_panel_draw(scene)
    check_worker_thread_path(scene)
    check_subprocess_backend(engine, umf, model)
    measure_keyframing(build_scene, umf, model, out_dir)
    measure_prompt_to_armatures(scene, umf, model)

    addon.unregister()
    assert not hasattr(bpy.types.Scene, "umf") and not hasattr(bpy.types, "UMF_OT_generate")
    assert not hasattr(bpy.types, "UMF_PT_generate")
    print("add-on generate: all checks passed")


def check_unknown_words(scene, umf, model):
    """Words the model does not know: a WARNING report naming them, and the scene generated all the same."""
    prompt = "a person zzqxv waves blorft"
    unknown = umf.Generator(model).unknown_words(prompt)
    assert "zzqxv" in unknown and "blorft" in unknown, unknown
    util.set_generation(scene, prompt=prompt, agents=2, seconds=2.0, seed=3, quality="FAST")
    before = scene.umf.last_collection
    reports = io.StringIO()
    with contextlib.redirect_stdout(reports):  # -b prints operator reports through Python's stdout
        assert bpy.ops.umf.generate() == {"FINISHED"}
    print(reports.getvalue(), end="")
    assert scene.umf.last_collection != before
    warnings = [line for line in reports.getvalue().splitlines() if line.startswith("Warning:")]
    assert len(warnings) == 1 and all(word in warnings[0] for word in unknown), reports.getvalue()
    print("unknown words: a warning naming them")


class RecordingLayout:
    """Stands in for UILayout (panels never draw in -b): checks that every
    property and operator a panel names exists, and records labels."""

    def __init__(self, log):
        self.log = log

    def prop(self, data, name, **kwargs):
        assert name in data.bl_rna.properties, f"panel draws a missing property {name!r}"
        self.log.append(("prop", name))

    def operator(self, idname, **kwargs):
        category, name = idname.split(".")
        assert hasattr(getattr(bpy.ops, category), name) and getattr(getattr(bpy.ops, category), name).idname()
        self.log.append(("operator", idname))
        return type("OperatorProperties", (), {})()

    def label(self, text="", **kwargs):
        self.log.append(("label", text))

    def row(self, **kwargs):
        return self

    def column(self, **kwargs):
        return self


def check_panel_draw(scene):
    from umf_blender import jobs, panel  # noqa: PLC0415
    for running in (False, True):
        log = []
        fake = type("Panel", (), {"layout": RecordingLayout(log)})()
        saved = jobs.current
        if running:
            jobs.current = type("Job", (), {"done": type("E", (), {"is_set": lambda self: False})(),
                                            "stage": "P-Flow", "fraction": 0.42})()
        try:
            scene.umf.target_rig = None
            panel.UMF_PT_generate.draw(fake, bpy.context)
            panel.UMF_PT_output.draw(fake, bpy.context)
        finally:
            jobs.current = saved
        ops = [entry[1] for entry in log if entry[0] == "operator"]
        if running:
            assert "umf.cancel" in ops and ("label", "P-Flow: 42%") in log, log
        else:
            assert "umf.generate" in ops and "umf.export" in ops and "umf.retarget" in ops, log
    print("panel: draws (idle and running) with existing properties and operators")


def check_worker_thread_path(scene):
    """The interactive path, driven by hand (no event loop in -b): the job on a
    worker thread, the timer callback applying it on the main thread; and a
    cancel from the main thread while the worker runs."""
    from umf_blender import generate_ops, jobs, preferences  # noqa: PLC0415
    util.set_generation(scene, prompt="a person runs", agents=2, seconds=2.0, seed=9, quality="FAST")
    job = jobs.Job(jobs.get_engine(preferences.get()), generate_ops.make_request(bpy.context))
    job.start()
    assert job.done.wait(300) and job.error is None, job.error
    before = scene.umf.last_collection
    assert generate_ops.poll_job(job) is None
    assert scene.umf.last_collection != before
    assert len([o for o in bpy.data.collections[scene.umf.last_collection].objects if o.type == "ARMATURE"]) == 2
    slow = generate_ops.make_request(bpy.context)
    slow.pflow_steps = (10000, 5)
    job = jobs.Job(jobs.get_engine(preferences.get()), slow)
    job.start()
    time.sleep(0.3)
    assert generate_ops.poll_job(job) == 0.1 and not job.done.is_set()
    job.cancel()
    assert job.done.wait(60) and job.cancelled, job.error
    print("worker thread: applied by the timer callback; cancel ->", job.error)


def check_subprocess_backend(engine, umf, model):
    """The `umf` command line fallback gives the same animations as the module."""
    if not os.environ.get("UMF_BIN"):
        print("subprocess backend: UMF_BIN not set, skipped")
        return
    request = engine.Request("two people walk together", agents=2, seconds=2.0, seed=3, quality="FAST",
                             model_path=model)
    cli = engine.Engine("SUBPROCESS")
    assert cli.name == "subprocess"
    cli_scene = cli.generate(request)
    from_cli = cli.animations(cli_scene)
    mod = engine.Engine("MODULE")
    module_scene = mod.generate(request)
    # The scene file rounds joints to about 1e-5 m; the same generation otherwise.
    rounding = float(np.abs(np.asarray(cli_scene.positions) - module_scene.positions).max())
    assert rounding < 1e-4, rounding
    # Rotations are compared on the same scene file: solving is sensitive to
    # 1e-5 m changes where a barely trained model's limbs are nearly straight.
    from_module = mod.animations(umf.read_scene_json(cli_scene.path))
    assert [a["name"] for a in from_cli] == [a["name"] for a in from_module]
    worst = 0.0
    for a, b in zip(from_cli, from_module):
        assert a["bone_names"] == b["bone_names"], (a["bone_names"], b["bone_names"])
        assert a["parents"] == b["parents"], (a["parents"], b["parents"])
        for key in ("rest_translations", "root_translations"):
            worst = max(worst, float(np.abs(np.asarray(a[key]) - b[key]).max()))
        dots = np.abs(np.sum(np.asarray(a["rotations"]) * b["rotations"], axis=-1))
        worst = max(worst, float(1.0 - dots.min()))
    print(f"RESULT subprocess backend vs module: joints differ by {rounding:.1e} m (file rounding), "
          f"animations of the same file by {worst:.1e}")
    assert worst < 1e-4
    bad = engine.Request("", agents=1, model_path=model)
    try:
        cli.generate(bad)
        raise AssertionError("an empty prompt was accepted")
    except engine.EngineError as e:
        print("subprocess report:", e)


def measure_keyframing(build_scene, umf, model, out_dir):
    """10 agents x 300 frames keyed with keyframe_points.add + foreach_set."""
    gen = umf.Generator(model)
    scene_obj = gen.generate("people dance", agents=1, seconds=3.0, seed=1, pflow_steps=(4, 1), sflow_steps=2)
    anim = umf.rig_animations(scene_obj)[0]
    reps = -(-300 // anim["rotations"].shape[0])
    anim = dict(anim, rotations=np.concatenate([anim["rotations"]] * reps)[:300],
                root_translations=np.concatenate([anim["root_translations"]] * reps)[:300])
    collection = build_scene.new_collection("keying_benchmark")
    rigs = [build_scene.create_armature(f"bench_{i}", anim, collection) for i in range(10)]
    times = []
    for _ in range(5):
        for obj, _, _ in rigs:
            if obj.animation_data and obj.animation_data.action:
                bpy.data.actions.remove(obj.animation_data.action)
        start = time.perf_counter()
        for obj, alignments, _ in rigs:
            build_scene.key_animation(obj, anim, alignments)
        times.append(time.perf_counter() - start)
    print(f"RESULT keyframing 10 agents x 300 frames: median {statistics.median(times) * 1000:.1f} ms "
          f"(runs: {', '.join(f'{t * 1000:.0f}' for t in times)} ms)")
    build_scene.remove_collection(collection)


def measure_prompt_to_armatures(scene, umf, model):
    info = umf.Generator(model).info()
    seconds = min(10.0, info["max_seconds"])
    util.set_generation(scene, prompt="two people walk together", agents=2, seconds=seconds, seed=11,
                        quality="DEFAULT")
    start = time.perf_counter()
    assert bpy.ops.umf.generate() == {"FINISHED"}
    elapsed = time.perf_counter() - start
    print(f"RESULT prompt to armatures, 2 agents x {seconds:g} s (model max {info['max_seconds']:g} s), "
          f"Default quality: {elapsed:.2f} s")


main()

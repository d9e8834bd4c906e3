"""Generate, cancel and randomise-seed operators."""
import functools
import random

import bpy

from . import build_scene, engine, jobs, preferences, retarget_ops


def make_request(context):
    s = context.scene.umf
    prefs = preferences.get(context)
    return engine.Request(prompt=s.prompt, agents=s.agents, seconds=s.seconds, seed=s.seed, quality=s.quality,
                          guidance=s.guidance, model_path=bpy.path.abspath(prefs.model_path) if prefs.model_path else "",
                          threads=prefs.threads, backend=prefs.backend, cli_path=prefs.cli_path,
                          keep_apart=s.keep_apart)


def scene_json_text(scene):
    if hasattr(scene, "to_json"):
        return scene.to_json()
    with open(scene.path) as f:
        return f.read()


def apply_job(context, job):
    """Main thread: the job's animations become armatures in a new collection;
    returns it, the armatures and the prompt's words the model does not know."""
    s = context.scene.umf
    s.generation_count += 1
    prefix = f"UMF{s.generation_count}"
    name = f"{prefix} {job.request.prompt.strip()[:40]}"
    previous = bpy.data.collections.get(s.last_collection) if s.replace_previous and s.last_collection else None
    collection, armatures = build_scene.build(job.animations, name=name, prefix=prefix,
                                              scene_json=scene_json_text(job.scene), replace=previous,
                                              context_scene=context.scene, with_mesh=s.with_mesh)
    s.last_collection = collection.name
    unknown = list(getattr(job.scene, "unknown_words", []))
    s.status = f"{len(armatures)} agents, {len(job.animations[0]['rotations'])} frames" + (
        f"; unknown words: {' '.join(unknown)}" if unknown else "")
    return collection, armatures, unknown


def redraw_panels():
    for window in getattr(bpy.context.window_manager, "windows", []):
        for area in window.screen.areas:
            if area.type == "VIEW_3D":
                area.tag_redraw()


class UMF_OT_generate(bpy.types.Operator):
    bl_idname = "umf.generate"
    bl_label = "Generate"
    bl_description = "Generate motion for the prompt: one armature per person"
    bl_options = {"REGISTER", "UNDO"}

    synchronous: bpy.props.BoolProperty(name="Synchronous", default=False, options={"SKIP_SAVE"},
                                        description="Block until done (always so in background mode)")

    def execute(self, context):
        if jobs.current is not None and not jobs.current.done.is_set():
            self.report({"ERROR"}, "A generation is already running")
            return {"CANCELLED"}
        request = make_request(context)
        try:
            request.check()
            job = jobs.Job(jobs.get_engine(preferences.get(context)), request)
        except engine.EngineError as e:
            self.report({"ERROR"}, str(e))
            return {"CANCELLED"}
        jobs.current = job
        if bpy.app.background or self.synchronous:
            job.run()
            return self.finish(context, job)
        context.scene.umf.status = "generating..."
        context.window_manager.progress_begin(0, 100)
        job.start()
        jobs.timer = functools.partial(poll_job, job)
        bpy.app.timers.register(jobs.timer, first_interval=0.1)
        return {"FINISHED"}

    def finish(self, context, job):
        if job.error:
            context.scene.umf.status = job.error
            self.report({"WARNING"} if job.cancelled else {"ERROR"}, job.error)
            return {"CANCELLED"}
        collection, armatures, unknown = apply_job(context, job)
        self.report({"INFO"}, f"Generated {len(armatures)} agents in '{collection.name}'")
        if unknown:
            # Generated all the same, so a warning: the motion may not show what those words ask for.
            self.report({"WARNING"}, f"Words the model does not know: {', '.join(unknown)}")
        retarget_after_generate(context, self)
        return {"FINISHED"}


def retarget_after_generate(context, reporter):
    """With a target rig chosen in the panel, the chosen agent goes onto it too."""
    s = context.scene.umf
    if s.target_rig is None:
        return
    try:
        retarget_ops.retarget_last(context, s.target_rig, s.bone_map, s.retarget_agent - 1)
    except engine.EngineError as e:
        reporter.report({"ERROR"}, f"Retargeting onto {s.target_rig.name} failed: {e}")


def poll_job(job):
    """Timer: mirrors progress into the UI; applies the result when the worker is done."""
    context = bpy.context
    wm = context.window_manager
    if not hasattr(context.scene, "umf"):
        return None  # the add-on was disabled meanwhile
    if not job.done.is_set():
        wm.progress_update(int(100 * job.fraction))
        context.scene.umf.status = f"{job.stage}: {100 * job.fraction:.0f}%"
        redraw_panels()
        return 0.1
    wm.progress_end()
    if job.error:
        context.scene.umf.status = job.error
        print("UMF:", job.error)
    else:
        apply_job(context, job)
        try:
            retarget_after_generate(context, _StatusReporter(context))
        except Exception as e:  # noqa: BLE001
            context.scene.umf.status = str(e)
    redraw_panels()
    return None


class _StatusReporter:
    """A report() for timer callbacks, which have no operator to report through."""

    def __init__(self, context):
        self.context = context

    def report(self, kind, message):
        self.context.scene.umf.status = message
        print("UMF:", message)


class UMF_OT_cancel(bpy.types.Operator):
    bl_idname = "umf.cancel"
    bl_label = "Cancel"
    bl_description = "Stop the running generation"

    def execute(self, context):
        if jobs.current is None or jobs.current.done.is_set():
            self.report({"WARNING"}, "Nothing is running")
            return {"CANCELLED"}
        jobs.current.cancel()
        return {"FINISHED"}


class UMF_OT_randomize_seed(bpy.types.Operator):
    bl_idname = "umf.randomize_seed"
    bl_label = "Randomise Seed"
    bl_description = "Pick a new random seed"
    bl_options = {"REGISTER", "UNDO"}

    def execute(self, context):
        context.scene.umf.seed = random.randrange(0, 2**31 - 1)
        return {"FINISHED"}


classes = (UMF_OT_generate, UMF_OT_cancel, UMF_OT_randomize_seed)

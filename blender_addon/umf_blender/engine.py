"""The add-on's link to the C++ core: the compiled `umf` module when it can be
imported (from the add-on's own lib/ folder first), else the `umf` command
line run as a subprocess, whose JSON and glTF output give the same data.

Nothing here touches bpy, so the worker thread may call any of it.
"""
import base64
import json
import os
import shutil
import struct
import subprocess
import sys
import tempfile

ADDON_DIR = os.path.dirname(os.path.abspath(__file__))
LIB_DIR = os.path.join(ADDON_DIR, "lib")

JOINT_NAMES = [
    "pelvis", "left_hip", "right_hip", "spine1", "left_knee", "right_knee", "spine2", "left_ankle",
    "right_ankle", "spine3", "left_foot", "right_foot", "neck", "left_collar", "right_collar", "head",
    "left_shoulder", "right_shoulder", "left_elbow", "right_elbow", "left_wrist", "right_wrist",
]
PARENTS = [-1, 0, 0, 0, 1, 2, 3, 4, 5, 6, 7, 8, 9, 9, 9, 12, 13, 14, 16, 17, 18, 19]

# Quality presets: (P-Flow low, high), S-Flow steps.
QUALITY_PRESETS = {"FAST": ((20, 5), 8), "DEFAULT": ((45, 5), 10), "HIGH": ((90, 10), 20)}


class EngineError(Exception):
    """A failure to show the user as a report: the message says what went wrong."""


class Cancelled(EngineError):
    pass


def import_module():
    """The compiled umf package, or None. The add-on's lib/ wins; then a folder
    named by $UMF_PYTHON_PATH (a build's python/ folder: Blender ignores
    $PYTHONPATH unless started with --python-use-system-env); then sys.path."""
    for folder in (os.environ.get("UMF_PYTHON_PATH", ""), LIB_DIR):
        if folder and os.path.isdir(os.path.join(folder, "umf")) and folder not in sys.path:
            sys.path.insert(0, folder)
    try:
        import umf  # noqa: PLC0415 - optional dependency
        return umf
    except ImportError:
        return None


def bundled_model_path():
    path = os.path.join(ADDON_DIR, "models", "umf-default.umf")
    return path if os.path.isfile(path) else ""


def find_cli(hint=""):
    for candidate in (hint, os.environ.get("UMF_BIN", ""), shutil.which("umf") or ""):
        if candidate and os.path.isfile(candidate) and os.access(candidate, os.X_OK):
            return candidate
    return ""


class Request:
    """Everything one generation needs, captured on the main thread."""

    def __init__(self, prompt, agents=1, seconds=6.0, seed=0, quality="DEFAULT", guidance=3.0, model_path="",
                 threads=0, backend="AUTO", cli_path="", keep_apart=True):
        self.prompt = prompt
        self.agents = agents
        self.seconds = seconds
        self.seed = seed
        self.pflow_steps, self.sflow_steps = QUALITY_PRESETS.get(quality, QUALITY_PRESETS["DEFAULT"])
        self.guidance = guidance
        self.keep_apart = keep_apart
        self.model_path = model_path
        self.threads = threads or (os.cpu_count() or 1)
        self.backend = backend
        self.cli_path = cli_path

    def check(self):
        """The cheap checks, so that obvious mistakes fail before any loading."""
        if not self.prompt.strip():
            raise EngineError("The prompt is empty: describe what the people do")
        if not 1 <= self.agents <= 10:
            raise EngineError(f"Agents must be between 1 and 10, got {self.agents}")
        if self.seconds <= 0:
            raise EngineError(f"Seconds must be positive, got {self.seconds}")
        if self.model_path and not os.path.isfile(self.model_path):
            raise EngineError(f"Model file not found: {self.model_path}")


class Engine:
    """One backend. generate() returns a scene handle; animations() turns it into
    per-agent rig animation dicts (see umf.rig_animations)."""

    def __init__(self, backend="AUTO", cli_path=""):
        self.module = None
        self.cli = ""
        if backend in ("AUTO", "MODULE"):
            self.module = import_module()
        if self.module is None and backend in ("AUTO", "SUBPROCESS"):
            self.cli = find_cli(cli_path)
        if self.module is None and not self.cli:
            wanted = {"MODULE": "the compiled umf module", "SUBPROCESS": "the umf command line"}.get(
                backend, "the compiled umf module or the umf command line")
            raise EngineError(f"Cannot find {wanted}: reinstall the add-on or set the backend in its preferences")
        self._generators = {}

    @property
    def name(self):
        return "module" if self.module is not None else "subprocess"

    def model_path(self, requested):
        if requested:
            return requested
        if bundled_model_path():
            return bundled_model_path()
        if self.module is not None:
            return self.module.default_model_path()
        return os.environ.get("UMF_MODEL", "")

    # --- generation ---------------------------------------------------------
    def generate(self, request, progress=None, cancel=None):
        """progress(fraction, stage) -> False to stop; cancel: an object with is_set()."""
        request.check()
        path = self.model_path(request.model_path)
        if self.module is not None:
            return self._generate_module(request, path, progress, cancel)
        return self._generate_cli(request, path, progress, cancel)

    def _generator(self, path):
        umf = self.module
        if path not in self._generators:
            try:
                self._generators[path] = umf.Generator(path)
            except umf.Error as e:
                raise EngineError(str(e)) from e
        return self._generators[path]

    def _generate_module(self, request, path, progress, cancel):
        umf = self.module
        generator = self._generator(path)

        def on_progress(fraction, stage):
            if cancel is not None and cancel.is_set():
                return False
            return True if progress is None else progress(fraction, stage) is not False

        try:
            return generator.generate(request.prompt, agents=request.agents, seconds=request.seconds,
                                      seed=request.seed, pflow_steps=request.pflow_steps,
                                      sflow_steps=request.sflow_steps, guidance=request.guidance,
                                      sflow_guidance=request.guidance,
                                      threads=request.threads, progress=on_progress,
                                      keep_apart=request.keep_apart)
        except umf.Cancelled as e:
            raise Cancelled("Generation cancelled") from e
        except umf.Error as e:
            raise EngineError(str(e)) from e

    def _run_cli(self, args, cancel=None):
        process = subprocess.Popen([self.cli, *map(str, args)], stdout=subprocess.PIPE, stderr=subprocess.PIPE,
                                   text=True)
        while True:
            try:
                out, err = process.communicate(timeout=0.2)
                break
            except subprocess.TimeoutExpired:
                if cancel is not None and cancel.is_set():
                    process.kill()
                    process.communicate()
                    raise Cancelled("Generation cancelled")
        if process.returncode != 0:
            lines = [line for line in err.strip().splitlines() if line.strip()]
            message = lines[-1] if lines else f"umf exited with code {process.returncode}"
            raise EngineError(message.removeprefix("umf: error: ").removeprefix("umf: "))
        return out, err

    def _generate_cli(self, request, path, progress, cancel):
        work = tempfile.mkdtemp(prefix="umf-blender-")
        out = os.path.join(work, "scene.json")
        args = ["generate", "--prompt", request.prompt, "--agents", request.agents, "--seconds", request.seconds,
                "--seed", request.seed, "--pflow-steps", "%d,%d" % request.pflow_steps,
                "--sflow-steps", request.sflow_steps, "--guidance", request.guidance,
                "--sflow-guidance", request.guidance, "--threads", request.threads,
                "--quiet", "--out", out]
        if not request.keep_apart:
            args.append("--no-keep-apart")
        if path:
            args += ["--model", path]
        if progress is not None:
            progress(0.0, "umf generate")
        self._run_cli(args, cancel)
        if progress is not None:
            progress(1.0, "done")
        return CliScene(out)

    # --- scene -> rig animations ----------------------------------------------
    def animations(self, scene, rig=None, bone_map="auto", in_place=False, lock_feet=True):
        if self.module is not None:
            umf = self.module
            try:
                return umf.rig_animations(scene, rig=rig, bone_map=bone_map, in_place=in_place, lock_feet=lock_feet)
            except umf.Error as e:
                raise EngineError(str(e)) from e
        return self._animations_cli(scene, rig, bone_map, in_place, lock_feet)

    def _animations_cli(self, scene, rig, bone_map, in_place, lock_feet):
        out = os.path.join(scene.work_dir, "animations.gltf")
        args = ["export", "--scene", scene.path, "--out", out]
        if rig is not None:
            rig_path = rig
            if isinstance(rig, dict):
                rig_path = os.path.join(scene.work_dir, "rig.json")
                with open(rig_path, "w") as f:
                    json.dump(rig, f)
            args += ["--rig", rig_path]
            if bone_map and bone_map != "auto":
                args += ["--map", bone_map]
        if in_place:
            args.append("--in-place")
        if not lock_feet:
            args.append("--no-foot-lock")
        self._run_cli(args)
        return read_gltf_animations(out, scene.fps)

    def export(self, scene, path, rig=None, bone_map="auto", z_up=False):
        if self.module is not None:
            umf = self.module
            try:
                return umf.export_scene(scene, path, rig=rig, bone_map=bone_map, z_up=z_up)
            except umf.Error as e:
                raise EngineError(str(e)) from e
        args = ["export", "--scene", scene.path, "--out", path]
        if rig is not None:
            args += ["--rig", rig]
            if bone_map and bone_map != "auto":
                args += ["--map", bone_map]
        if z_up:
            args.append("--z-up")
        _, err = self._run_cli(args)
        # `umf export` names every file it wrote (several BVH files for several people).
        return [line[len("wrote "):] for line in err.splitlines() if line.startswith("wrote ")]

    def unknown_words(self, scene):
        return list(scene.unknown_words)


class CliScene:
    """A scene written by `umf generate` (the subprocess backend's handle)."""

    def __init__(self, path):
        self.path = path
        self.work_dir = os.path.dirname(path)
        with open(path) as f:
            data = json.load(f)
        self.fps = float(data["fps"])
        self.prompt = data.get("prompt", "")
        self.seed = data.get("seed", 0)
        self.unknown_words = data.get("unknown_words", [])
        self.agent_names = [a["name"] for a in data["agents"]]
        self.num_agents = len(self.agent_names)
        self.num_frames = len(data["agents"][0]["positions"]) if data["agents"] else 0
        self.positions = [a["positions"] for a in data["agents"]]  # nested lists [A][T][22][3]


def read_gltf_animations(path, fps):
    """Per-agent animation dicts (as umf.rig_animations returns, with lists for
    arrays) from a glTF written by the core: one scene node per agent holding
    its bone tree (nodes named "<agent>:<bone>"), one animation whose channels
    key every bone's rotation (x, y, z, w) and the first bone's translation."""
    with open(path) as f:
        gltf = json.load(f)
    buffers = []
    for b in gltf["buffers"]:
        uri = b["uri"]
        if uri.startswith("data:"):
            buffers.append(base64.b64decode(uri.split(",", 1)[1]))
        else:
            with open(os.path.join(os.path.dirname(path), uri), "rb") as f:
                buffers.append(f.read())

    def accessor(index):
        a = gltf["accessors"][index]
        view = gltf["bufferViews"][a["bufferView"]]
        width = {"SCALAR": 1, "VEC3": 3, "VEC4": 4}[a["type"]]
        start = view.get("byteOffset", 0) + a.get("byteOffset", 0)
        stride = view.get("byteStride", 4 * width)
        data = buffers[view["buffer"]]
        return [list(struct.unpack_from("<%df" % width, data, start + i * stride)) for i in range(a["count"])]

    nodes = gltf["nodes"]
    keyed = {}
    for anim in gltf.get("animations", []):
        for ch in anim["channels"]:
            values = accessor(anim["samplers"][ch["sampler"]]["output"])
            keyed[(ch["target"]["node"], ch["target"]["path"])] = values
    out = []
    for agent_node in gltf["scenes"][gltf.get("scene", 0)]["nodes"]:
        agent = nodes[agent_node].get("name", f"agent_{len(out) + 1}")
        # The writer stores an agent's bones in rig order (parents first) as
        # consecutive nodes, so node order is bone order.
        parent_node, stack = {}, list(nodes[agent_node].get("children", []))
        while stack:
            n = stack.pop()
            for c in nodes[n].get("children", []):
                parent_node[c] = n
                stack.append(c)
        order = sorted({*parent_node, *nodes[agent_node].get("children", [])})
        index = {n: i for i, n in enumerate(order)}
        parents = [index.get(parent_node.get(n), -1) for n in order]
        names = [nodes[n].get("name", "").split(":", 1)[-1] for n in order]
        rest_t = [nodes[n].get("translation", [0.0, 0.0, 0.0]) for n in order]
        rest_r = [[q[3], q[0], q[1], q[2]] for q in (nodes[n].get("rotation", [0, 0, 0, 1]) for n in order)]
        root = keyed.get((order[0], "translation"))
        frames = len(root) if root else max((len(v) for (n, p), v in keyed.items() if n in order), default=1)
        rotations = []
        for t in range(frames):
            row = []
            for b, n in enumerate(order):
                q = keyed.get((n, "rotation"))
                row.append([q[t][3], q[t][0], q[t][1], q[t][2]] if q else rest_r[b])
            rotations.append(row)
        out.append({"name": agent, "fps": fps, "bone_names": names, "parents": parents,
                    "rest_translations": rest_t, "rest_rotations": rest_r,
                    "root_translations": root or [rest_t[0]] * frames, "rotations": rotations})
    return out

def scene_from_json_text(eng, text):
    """A scene handle for `eng` from scene JSON text (stored on a collection)."""
    if eng.module is not None:
        try:
            return eng.module.Scene.from_json(text)
        except eng.module.Error as e:
            raise EngineError(str(e)) from e
    work = tempfile.mkdtemp(prefix="umf-blender-")
    path = os.path.join(work, "scene.json")
    with open(path, "w") as f:
        f.write(text)
    return CliScene(path)

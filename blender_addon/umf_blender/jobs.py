"""Generation jobs: the engine work (no bpy) on a worker thread, results
applied on the main thread by a bpy.app.timers poll. In background mode
(`blender -b`) there is no event loop, so the same job runs synchronously."""
import threading
import traceback

from . import engine

_engines = {}


def get_engine(prefs):
    key = (prefs.backend, prefs.cli_path)
    if key not in _engines:
        _engines[key] = engine.Engine(prefs.backend, prefs.cli_path)
    return _engines[key]


def forget_engines():
    _engines.clear()


class Job:
    """One generation: request in; scene, animations or an error out."""

    def __init__(self, eng, request, rig=None, bone_map="auto"):
        self.engine = eng
        self.request = request
        self.cancel_event = threading.Event()
        self.fraction = 0.0
        self.stage = "starting"
        self.scene = None
        self.animations = None
        self.error = None          # a message for the user
        self.cancelled = False
        self.done = threading.Event()
        self.thread = None

    def _progress(self, fraction, stage):
        self.fraction = float(fraction)
        self.stage = stage
        return not self.cancel_event.is_set()

    def run(self):
        try:
            self.scene = self.engine.generate(self.request, progress=self._progress, cancel=self.cancel_event)
            self.stage = "solving rotations"
            self.animations = self.engine.animations(self.scene)
        except engine.Cancelled:
            self.cancelled = True
            self.error = "Generation cancelled"
        except engine.EngineError as e:
            self.error = str(e)
        except Exception as e:  # noqa: BLE001 - a bug must still reach the user as a report
            traceback.print_exc()
            self.error = f"Unexpected error: {e}"
        finally:
            self.done.set()

    def start(self):
        self.thread = threading.Thread(target=self.run, name="umf-generate", daemon=True)
        self.thread.start()

    def cancel(self):
        self.cancel_event.set()


# The job the panel shows (one at a time) and the timer polling it.
current = None
timer = None


def stop_all():
    """On unregister: cancel the running job and drop its timer."""
    import bpy  # noqa: PLC0415 - this module's job code stays bpy-free

    global timer
    if current is not None:
        current.cancel()
    if timer is not None and bpy.app.timers.is_registered(timer):
        bpy.app.timers.unregister(timer)
    timer = None

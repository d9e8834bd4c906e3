"""Type stubs for the umf package (the compiled `_umf` extension)."""
from os import PathLike
from typing import Any, Callable, Dict, List, Optional, Sequence, Tuple, Union

import numpy as np
import numpy.typing as npt

JOINT_NAMES: List[str]
"""The 22 SMPL joint names in order (pelvis, left_hip, right_hip, ...)."""
PARENTS: List[int]
"""Parent index of every joint, -1 for the pelvis."""

class Error(Exception):
    """Base of every error raised by the core."""

class DataError(Error, OSError):
    """A file is missing, unreadable or not in its documented format; the message names the file."""

class InvalidArgument(Error, ValueError):
    """An argument is out of range (empty prompt, agents < 1, seconds outside the model's range, ...)."""

class Cancelled(Error):
    """generate() was stopped by a CancelToken or by the progress callback (returning False or raising;
    a raised exception is the __cause__)."""

class CancelToken:
    """A flag any thread may set to stop a running Generator.generate()."""
    def __init__(self) -> None: ...
    def cancel(self) -> None:
        """Ask the running generate() to stop; it raises umf.Cancelled at its next step."""
    def reset(self) -> None:
        """Clear the flag so the token can be reused."""
    @property
    def cancelled(self) -> bool: ...

class Scene:
    """N people's motion on the SMPL-22 skeleton in one world frame: Y up, metres, body faces +Z."""
    def __init__(self, positions: npt.ArrayLike, fps: float = 20.0, contacts: Optional[npt.ArrayLike] = None,
                 rotations_6d: Optional[npt.ArrayLike] = None, prompt: str = "", seed: int = 0,
                 agent_names: Optional[Sequence[str]] = None) -> None:
        """A scene from arrays: positions [A, T, 22, 3], contacts [A, T, 4], rotations_6d [A, T, 22, 6]."""
    # Read-only, as every attribute of a Scene: a scene is changed by making a new one.
    @property
    def fps(self) -> float: ...
    @property
    def prompt(self) -> str: ...
    @property
    def seed(self) -> int: ...
    @property
    def model(self) -> str: ...
    @property
    def unknown_words(self) -> List[str]: ...
    @property
    def num_agents(self) -> int: ...
    @property
    def num_frames(self) -> int: ...
    @property
    def agent_names(self) -> List[str]: ...
    @property
    def positions(self) -> npt.NDArray[np.float32]:
        """Joint positions, float32 [agents, frames, 22, 3] (a copy)."""
    @property
    def contacts(self) -> Optional[npt.NDArray[np.float32]]:
        """Foot contacts {l_ankle, l_foot, r_ankle, r_foot} as 0/1, float32 [agents, frames, 4], or None."""
    @property
    def rotations_6d(self) -> Optional[npt.NDArray[np.float32]]:
        """Predicted local joint rotations in 6D form, float32 [agents, frames, 22, 6], or None."""
    @property
    def joint_names(self) -> List[str]: ...
    @property
    def parents(self) -> List[int]: ...
    def to_json(self) -> str:
        """The scene file's JSON text (deterministic)."""
    @staticmethod
    def from_json(text: str) -> "Scene": ...

ProgressCallback = Callable[[float, str], Optional[bool]]

class Generator:
    """A loaded model. One generate() runs at a time per Generator (calls from other threads wait)."""
    def __init__(self, model_path: Optional[str] = None) -> None:
        """Loads the model file (None: default_model_path()); raises DataError for a missing or bad file."""
    @property
    def model_path(self) -> str: ...
    def info(self) -> Dict[str, Any]:
        """name, path, fps, min_seconds, max_seconds, max_agents, parameters, description."""
    def unknown_words(self, prompt: str) -> List[str]:
        """Words of the prompt the model does not know."""
    def generate(self, prompt: str, agents: int = 1, seconds: float = 6.0, seed: int = 0,
                 pflow_steps: Tuple[int, int] = (45, 5), sflow_steps: int = 10, guidance: float = 3.0,
                 threads: int = 0, progress: Optional[ProgressCallback] = None,
                 cancel: Optional[CancelToken] = None, keep_apart: bool = True,
                 solve_skeleton: bool = True, precision: str = "fp32") -> Scene:
        """Generates a scene. The GIL is released while the core works. threads=0 uses every core
        (os.cpu_count()). progress(fraction, stage) is called with increasing fractions from the
        generating thread; returning False or raising cancels. keep_apart=False keeps the model's
        placement where people overlap; solve_skeleton=False returns the decoder's joints.
        precision="bf16" runs the matrix products in bfloat16 (faster on CPUs with avx512_bf16).
        Raises InvalidArgument, Cancelled."""

RigLike = Union[None, str, PathLike, Dict[str, Any]]
BoneMapLike = Union[str, Dict[str, str]]

def rig_animations(scene: Scene, rig: RigLike = None, bone_map: BoneMapLike = "auto", in_place: bool = False,
                   lock_feet: bool = True, smoothing: float = 0.5) -> List[Dict[str, Any]]:
    """Per agent: name, fps, bone_names, parents, rest_translations [B, 3], rest_rotations [B, 4] (w, x, y, z),
    root_translations [T, 3], rotations [T, B, 4] (w, x, y, z; local, rest included). Without a rig: the
    SMPL-22 skeleton; with one (file path or rig JSON dict): retargeted onto it. Y up, metres.
    smoothing: the rotation solver's zero-phase Gaussian, in frames (0: none). Agents whose rotations already
    reproduce their joints (scenes from generate, which solves) are taken as they are: smoothing and lock_feet
    then change nothing."""

def export_scene(scene: Scene, path: Union[str, PathLike], rig: RigLike = None, bone_map: BoneMapLike = "auto",
                 in_place: bool = False, lock_feet: bool = True, z_up: bool = False,
                 smoothing: float = 0.5) -> List[str]:
    """Writes .json, .bvh (one file per agent when several), .fbx, .gltf or .glb; returns the files written."""

def motion_quality(positions: np.ndarray, fps: float) -> Dict[str, float]:
    """How one person's motion [frames, 22, 3] looks, from joint positions alone: skating_ratio, ankle_swing_m,
    ankle_gap_m, cadence_hz, foot_lift_m, stance_foot_speed_m_s, body_speed_m_s, travel_m, jerk_peak_ratio,
    jerk_peak_frame."""
def read_scene_json(path: str) -> Scene: ...
def write_scene_json(scene: Scene, path: str) -> None: ...
def read_rig(path: str) -> Dict[str, Any]:
    """A rig file (.bvh, .fbx, .gltf, .glb, .dae, .json) as rig JSON."""
def validate_rig_json(rig: Dict[str, Any]) -> Dict[str, Any]:
    """Checks a rig JSON dict and returns it normalised (parents first); raises DataError."""
def detect_bone_map(rig: Union[str, PathLike, Dict[str, Any]]) -> Tuple[str, Dict[str, str]]:
    """(preset name or "topology", {smpl joint: rig bone})."""
def bone_map_presets() -> List[str]: ...
def default_model_path() -> str: ...

"""The `umf` Python module (pybind11) against a tiny model.

Run with the system Python and the built package on the path:
    PYTHONPATH=build/python UMF_TEST_MODEL=tiny.umf /usr/bin/python3 -m pytest tests/python/test_bindings.py
Without UMF_TEST_MODEL the conftest's tiny_model fixture trains one (needs UMF_BIN).
"""
import os
import threading
import time

import numpy as np
import pytest

import umf

SECONDS = 3.0


@pytest.fixture(scope="module")
def model_path(request):
    path = os.environ.get("UMF_TEST_MODEL")
    if path:
        assert os.path.isfile(path), f"UMF_TEST_MODEL={path} does not exist"
        return path
    return str(request.getfixturevalue("tiny_model"))


@pytest.fixture(scope="module")
def generator(model_path):
    return umf.Generator(model_path)


@pytest.fixture(scope="module")
def scene(generator):
    return generator.generate("a person walks forward", agents=2, seconds=SECONDS, seed=7, threads=1)


def fk(anim):
    """World bone origins [T, B, 3] from a rig_animations entry, in numpy."""
    def qmul(a, b):
        aw, ax, ay, az = np.moveaxis(a, -1, 0)
        bw, bx, by, bz = np.moveaxis(b, -1, 0)
        return np.stack([aw * bw - ax * bx - ay * by - az * bz, aw * bx + ax * bw + ay * bz - az * by,
                         aw * by - ax * bz + ay * bw + az * bx, aw * bz + ax * by - ay * bx + az * bw], -1)

    def qrot(q, v):
        u, w = q[..., 1:], q[..., :1]
        t = 2.0 * np.cross(u, v)
        return v + w * t + np.cross(u, t)

    rot = anim["rotations"].astype(np.float64)
    frames, bones = rot.shape[:2]
    pos = np.zeros((frames, bones, 3))
    world = np.zeros((frames, bones, 4))
    for b, p in enumerate(anim["parents"]):
        if p < 0:
            pos[:, b] = anim["root_translations"]
            world[:, b] = rot[:, b]
        else:
            pos[:, b] = pos[:, p] + qrot(world[:, p], np.broadcast_to(anim["rest_translations"][b], (frames, 3)))
            world[:, b] = qmul(world[:, p], rot[:, b])
    return pos


def test_package_exports():
    for name in umf.__all__:
        assert hasattr(umf, name), name
    assert len(umf.JOINT_NAMES) == 22 and umf.PARENTS[0] == -1
    assert issubclass(umf.DataError, OSError) and issubclass(umf.DataError, umf.Error)
    assert issubclass(umf.InvalidArgument, ValueError) and issubclass(umf.InvalidArgument, umf.Error)
    assert issubclass(umf.Cancelled, umf.Error) and not issubclass(umf.Cancelled, ValueError)


def test_info_and_unknown_words(generator, model_path):
    info = generator.info()
    assert info["fps"] > 0 and info["max_agents"] >= 3 and info["max_seconds"] >= SECONDS
    assert info["path"] == model_path and info["parameters"] > 0
    assert "zzqxv" in generator.unknown_words("a person zzqxv walks")


def test_shapes_and_dtypes(scene, generator):
    fps = generator.info()["fps"]
    frames = round(SECONDS * fps)
    assert scene.fps == pytest.approx(fps)
    assert scene.num_agents == 2 and scene.num_frames == frames
    assert scene.positions.dtype == np.float32 and scene.positions.shape == (2, frames, 22, 3)
    assert scene.contacts is not None and scene.contacts.dtype == np.float32
    assert scene.contacts.shape == (2, frames, 4)
    assert scene.rotations_6d is not None and scene.rotations_6d.shape == (2, frames, 22, 6)
    assert scene.joint_names == umf.JOINT_NAMES and scene.parents == umf.PARENTS
    assert scene.prompt == "a person walks forward" and scene.seed == 7
    assert scene.agent_names == ["agent_1", "agent_2"]
    assert isinstance(scene.unknown_words, list)
    assert np.isfinite(scene.positions).all()


def test_same_seed_same_arrays_different_seed_differs(generator):
    a = generator.generate("two people dance", agents=2, seconds=2.0, seed=3, threads=1)
    b = generator.generate("two people dance", agents=2, seconds=2.0, seed=3, threads=1)
    c = generator.generate("two people dance", agents=2, seconds=2.0, seed=4, threads=1)
    np.testing.assert_array_equal(a.positions, b.positions)
    assert not np.array_equal(a.positions, c.positions)


def test_bf16_is_deterministic_and_close_to_fp32(generator):
    kwargs = dict(agents=2, seconds=2.0, seed=4, keep_apart=False, solve_skeleton=False)
    fp32 = generator.generate("two people wave", **kwargs)
    bf16 = generator.generate("two people wave", precision="bf16", **kwargs)
    again = generator.generate("two people wave", precision="bf16", **kwargs)
    np.testing.assert_array_equal(bf16.positions, again.positions)
    assert not np.array_equal(fp32.positions, bf16.positions)
    # Rounding only: millimetres on this model, against joints spread over a metre.
    assert np.linalg.norm(fp32.positions - bf16.positions, axis=-1).mean() < 0.01


def test_sflow_guidance_changes_the_further_people_only(generator):
    kwargs = dict(agents=2, seconds=2.0, seed=4, keep_apart=False, threads=1)
    base = generator.generate("two people wave", **kwargs)
    other = generator.generate("two people wave", sflow_guidance=1.0, **kwargs)
    np.testing.assert_array_equal(base.positions[0], other.positions[0])
    assert not np.array_equal(base.positions[1], other.positions[1])
    with pytest.raises(umf.InvalidArgument, match="S-Flow guidance"):
        generator.generate("two people wave", sflow_guidance=-1.0, **kwargs)
    # Guiding S-Flow's whole path, not only its start, also changes the further people only.
    throughout = generator.generate("two people wave", sflow_guided_until=1.0, **kwargs)
    np.testing.assert_array_equal(base.positions[0], throughout.positions[0])
    assert not np.array_equal(base.positions[1], throughout.positions[1])
    with pytest.raises(umf.InvalidArgument, match=r"guided part of the path must be in \(0, 1\]"):
        generator.generate("two people wave", sflow_guided_until=0.0, **kwargs)


def test_progress_increases_to_one(generator):
    calls = []
    generator.generate("a person jumps", agents=3, seconds=2.0, seed=1, progress=lambda f, s: calls.append((f, s)))
    fractions = [f for f, _ in calls]
    assert len(fractions) > 5
    assert all(b >= a for a, b in zip(fractions, fractions[1:]))
    assert fractions[-1] == pytest.approx(1.0)
    assert {"P-Flow", "S-Flow"} <= {s for _, s in calls}


def test_cancel_token_raises_cancelled(generator):
    token = umf.CancelToken()
    calls = []

    def progress(fraction, stage):
        calls.append(fraction)
        if len(calls) == 3:
            token.cancel()

    with pytest.raises(umf.Cancelled, match="cancelled"):
        generator.generate("a person walks", seconds=2.0, progress=progress, cancel=token)
    assert token.cancelled and len(calls) <= 4
    # A token cancelled from another thread while generate runs without a callback.
    token = umf.CancelToken()
    timer = threading.Timer(0.05, token.cancel)
    timer.start()
    with pytest.raises(umf.Cancelled):
        generator.generate("a person walks", seconds=2.0, pflow_steps=(5000, 5), threads=1, cancel=token)
    timer.join()


def test_progress_returning_false_or_raising_cancels(generator):
    with pytest.raises(umf.Cancelled):
        generator.generate("a person walks", seconds=2.0, progress=lambda f, s: False)

    def boom(fraction, stage):
        raise RuntimeError("stop here")

    with pytest.raises(umf.Cancelled) as info:
        generator.generate("a person walks", seconds=2.0, progress=boom)
    assert isinstance(info.value.__cause__, RuntimeError) and "stop here" in str(info.value.__cause__)


def test_bad_input_raises_documented_exceptions(generator, tmp_path):
    with pytest.raises(umf.InvalidArgument, match="prompt") as e:
        generator.generate("   ", seconds=2.0)
    assert isinstance(e.value, ValueError)
    with pytest.raises(umf.InvalidArgument, match="agents"):
        generator.generate("a person walks", agents=0, seconds=2.0)
    with pytest.raises(umf.InvalidArgument, match="seconds"):
        generator.generate("a person walks", seconds=1000.0)
    with pytest.raises(umf.InvalidArgument, match="threads"):
        generator.generate("a person walks", seconds=2.0, threads=-1)
    with pytest.raises(umf.InvalidArgument, match="precision"):
        generator.generate("a person walks", seconds=2.0, precision="fp16")
    missing = tmp_path / "missing.umf"
    with pytest.raises(umf.DataError, match="missing.umf") as e:
        umf.Generator(str(missing))
    assert isinstance(e.value, OSError)
    with pytest.raises(umf.DataError, match="nope.json"):
        umf.read_scene_json(str(tmp_path / "nope.json"))


def test_generate_releases_the_gil(generator):
    count = [0]
    stop = threading.Event()

    def spin():
        while not stop.is_set():
            count[0] += 1

    thread = threading.Thread(target=spin)
    thread.start()
    time.sleep(0.05)
    # Count only inside the calls, and call until they add up to half a second,
    # however fast this machine is.
    elapsed, during = 0.0, 0
    while elapsed < 0.5:
        before = count[0]
        start = time.perf_counter()
        generator.generate("a person walks", agents=2, seconds=3.0, pflow_steps=(300, 20), sflow_steps=50, threads=1)
        elapsed += time.perf_counter() - start
        during += count[0] - before
    stop.set()
    thread.join()
    # With the GIL held the counter would stand still inside every call.
    print(f"generate took {elapsed:.2f} s in all; the other thread counted {during}")
    assert during > 10000


def test_generators_on_several_threads_at_once_match_one_alone(generator):
    # Threads sharing one model share its packed products and split stacks.
    # Whatever else they share must not change a result. (The race this kind
    # of sharing once had, a scratch buffer, changed one product in about 90;
    # the C++ tests PackedLayersServeSeveralThreadsAtOnce and
    # TensorParallelStackGivesTheSameBytesOnAnyThreadCount catch it. Here it
    # seldom reached a whole generation.)
    kwargs = dict(agents=3, seconds=2.0, seed=5, threads=2)
    expected = generator.generate("two people shake hands, then a third walks up and waves", **kwargs)
    results, errors = [], []

    def run():
        try:
            for _ in range(3):
                results.append(generator.generate("two people shake hands, then a third walks up and waves", **kwargs))
        except Exception as error:  # reported below, not lost in the thread
            errors.append(error)

    threads = [threading.Thread(target=run) for _ in range(3)]
    for thread in threads:
        thread.start()
    for thread in threads:
        thread.join()
    assert not errors
    assert len(results) == 9
    for scene in results:
        np.testing.assert_array_equal(scene.positions, expected.positions)


def test_scene_json_round_trip(scene, tmp_path):
    path = tmp_path / "scene.json"
    umf.write_scene_json(scene, str(path))
    back = umf.read_scene_json(str(path))
    np.testing.assert_allclose(back.positions, scene.positions, atol=1e-5)
    assert back.prompt == scene.prompt and back.to_json() == umf.Scene.from_json(scene.to_json()).to_json()


def test_export_scene_writes_files(scene, tmp_path):
    for name in ("scene.fbx", "scene.glb", "scene.gltf", "scene.json"):
        written = umf.export_scene(scene, tmp_path / name)
        assert written == [str(tmp_path / name)] and os.path.getsize(written[0]) > 1000
    bvh = umf.export_scene(scene, str(tmp_path / "scene.bvh"), z_up=True)
    assert sorted(os.path.basename(p) for p in bvh) == ["scene_agent_1.bvh", "scene_agent_2.bvh"]
    assert all(open(p).read().startswith("HIERARCHY") for p in bvh)
    with pytest.raises(umf.InvalidArgument, match="extension|format"):
        umf.export_scene(scene, str(tmp_path / "scene.xyz"))
    with pytest.raises(umf.DataError, match="does not exist"):
        umf.export_scene(scene, str(tmp_path / "no" / "scene.fbx"))


def clean_scene(reference):
    """A scene whose joints come from forward kinematics of a fixed skeleton
    (smooth rotations, walking root): the solver can reproduce it exactly."""
    anim = umf.rig_animations(reference, lock_feet=False)[0]
    frames, rng = 60, np.random.default_rng(0)
    t = np.linspace(0.0, 2.0 * np.pi, frames)[:, None]
    axes = rng.normal(size=(22, 3))
    axes /= np.linalg.norm(axes, axis=1, keepdims=True)
    angles = 0.35 * np.sin(t + rng.uniform(0, 6, size=22))  # [T, 22]
    rot = np.concatenate([np.cos(angles / 2)[..., None], np.sin(angles / 2)[..., None] * axes[None]], -1)
    root = np.stack([0.5 * t[:, 0], np.full(frames, anim["rest_translations"][0][1]), 0.1 * np.sin(t[:, 0])], -1)
    synthetic = dict(anim, rotations=rot, root_translations=root)
    positions = fk(synthetic).astype(np.float32)[None]
    return umf.Scene(positions, fps=20.0, prompt="synthetic")


def test_rig_animations_round_trip(scene):
    source = clean_scene(scene)
    # Without the solver's light smoothing the FK reproduces the joints exactly.
    anims = umf.rig_animations(source, lock_feet=False, smoothing=0.0)
    assert len(anims) == 1
    a = anims[0]
    assert a["name"] == "agent_1" and a["bone_names"] == umf.JOINT_NAMES and a["parents"] == umf.PARENTS
    assert a["rest_translations"].shape == (22, 3) and a["rest_rotations"].shape == (22, 4)
    assert a["root_translations"].shape == (60, 3) and a["rotations"].shape == (60, 22, 4)
    np.testing.assert_allclose(np.linalg.norm(a["rotations"], axis=-1), 1.0, atol=1e-4)
    error = np.linalg.norm(fk(a) - source.positions[0], axis=-1).max()
    print(f"rig_animations FK vs joints (clean scene, no smoothing): max {100 * error:.2f} cm")
    assert error < 0.02
    # The default smoothing (0.5 frames) moves joints a little, most at the clip's ends.
    smoothed = np.linalg.norm(fk(umf.rig_animations(source, lock_feet=False)[0]) - source.positions[0], axis=-1)
    print(f"rig_animations FK vs joints (clean scene, default smoothing): median {100 * np.median(smoothed):.2f} cm, "
          f"max {100 * smoothed.max():.2f} cm")
    assert np.median(smoothed) < 0.01 and smoothed.max() < 0.05
    # The generated scene: the solver keeps the estimated skeleton's bone lengths,
    # so joints of a barely trained model are only matched approximately.
    for anim, joints in zip(umf.rig_animations(scene, lock_feet=False), scene.positions):
        assert anim["rotations"].shape == (scene.num_frames, 22, 4)
        gen_error = np.linalg.norm(fk(anim) - joints, axis=-1)
        print(f"rig_animations FK vs generated joints: median {100 * np.median(gen_error):.2f} cm, "
              f"max {100 * gen_error.max():.2f} cm")
    in_place = umf.rig_animations(scene, in_place=True)[0]
    np.testing.assert_allclose(in_place["root_translations"][:, [0, 2]], 0.0, atol=1e-6)


def rig_json_from_animation(anim, prefix="mine_"):
    bones = []
    for b, name in enumerate(anim["bone_names"]):
        p = anim["parents"][b]
        bones.append({"name": prefix + name, "parent": None if p < 0 else prefix + anim["bone_names"][p],
                      "translation": [float(x) for x in anim["rest_translations"][b]],
                      "rotation": [float(x) for x in anim["rest_rotations"][b]]})
    return {"format": "umf-rig", "version": 1, "units": "metres", "up": "+Y", "bones": bones}


def test_rig_as_dict_and_file(scene, tmp_path):
    source = clean_scene(scene)
    smpl = umf.rig_animations(source, lock_feet=False)[0]
    rig = rig_json_from_animation(smpl)
    bone_map = {name: "mine_" + name for name in umf.JOINT_NAMES}
    on_rig = umf.rig_animations(source, rig=rig, bone_map=bone_map, lock_feet=False)[0]
    assert on_rig["bone_names"] == ["mine_" + n for n in umf.JOINT_NAMES]
    error = np.linalg.norm(fk(on_rig) - fk(smpl), axis=-1).max()
    print(f"retargeted onto the same skeleton as a dict: max {100 * error:.2f} cm")
    assert error < 0.02
    # The same rig from a file, with the preset map on SMPL names.
    plain = rig_json_from_animation(smpl, prefix="")
    path = tmp_path / "rig.json"
    path.write_text(__import__("json").dumps(plain))
    from_file = umf.rig_animations(source, rig=str(path), bone_map="smpl", lock_feet=False)[0]
    assert np.linalg.norm(fk(from_file) - fk(smpl), axis=-1).max() < 0.02
    assert umf.detect_bone_map(plain)[1]["left_knee"] == "left_knee"
    with pytest.raises(umf.InvalidArgument, match="needs a rig"):
        umf.detect_bone_map(None)
    written = umf.export_scene(source, tmp_path / "on_rig.fbx", rig=rig, bone_map=bone_map)
    assert os.path.getsize(written[0]) > 1000
    with pytest.raises(umf.DataError):
        umf.rig_animations(source, rig={"format": "umf-rig", "version": 1, "bones": []})
    with pytest.raises(umf.Error):
        umf.rig_animations(source, rig={"format": "umf-rig", "version": 1, "bones": [
            {"name": "a", "parent": None, "translation": [0, 1, 0], "rotation": [1, 0, 0, 0]}]})

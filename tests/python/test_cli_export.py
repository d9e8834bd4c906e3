"""`umf generate --out x.bvh|.fbx|.glb` and `umf export`: files of every
format, one BVH per agent, retargeting onto a real CMU skeleton, and the
documented errors. The BVH files are read back here by an independent numpy
reader (hierarchy + ZYX Euler forward kinematics), so a real clip exported
through the solver must come back to the same joints."""
import json
import pathlib

import numpy as np
import pytest

CMU_BVH = pathlib.Path("/usr/share/assimp/models/BVH/01_01.bvh")


def read_bvh_world_positions(path):
    """-> (names, fps, positions [T, J, 3]) of every ROOT/JOINT."""
    tokens = pathlib.Path(path).read_text().split()
    names, parents, offsets, channels = [], [], [], []
    stack, i, last = [], 0, -1
    while tokens[i] != "MOTION":
        t = tokens[i]
        if t in ("ROOT", "JOINT"):
            names.append(tokens[i + 1])
            parents.append(stack[-1] if stack else -1)
            last = len(names) - 1
            i += 2
        elif t == "End":
            last = None  # End Site: offsets and braces only
            i += 2
        elif t == "{":
            stack.append(last)
            i += 1
        elif t == "}":
            stack.pop()
            i += 1
        elif t == "OFFSET":
            if last is not None and len(offsets) < len(names):
                offsets.append([float(v) for v in tokens[i + 1:i + 4]])
            i += 4
        elif t == "CHANNELS":
            n = int(tokens[i + 1])
            channels.append(tokens[i + 2:i + 2 + n])
            i += 2 + n
        else:
            i += 1
    frames = int(tokens[i + 2])
    frame_time = float(tokens[i + 5])
    values = np.array(tokens[i + 6:], dtype=float).reshape(frames, -1)

    def axis_rotation(axis, degrees):
        a = np.radians(degrees)
        c, s = np.cos(a), np.sin(a)
        return {"X": np.array([[1, 0, 0], [0, c, -s], [0, s, c]]),
                "Y": np.array([[c, 0, s], [0, 1, 0], [-s, 0, c]]),
                "Z": np.array([[c, -s, 0], [s, c, 0], [0, 0, 1]])}[axis]

    out = np.zeros((frames, len(names), 3))
    for f in range(frames):
        col, world_rot, world_pos = 0, [None] * len(names), [None] * len(names)
        for j, chans in enumerate(channels):
            local_pos, local_rot = np.array(offsets[j]), np.eye(3)
            for ch in chans:
                v = values[f, col]
                col += 1
                if ch.endswith("position"):
                    local_pos["XYZ".index(ch[0])] = v
                else:
                    local_rot = local_rot @ axis_rotation(ch[0], v)
            p = parents[j]
            if p < 0:
                world_rot[j], world_pos[j] = local_rot, local_pos
            else:
                world_rot[j] = world_rot[p] @ local_rot
                world_pos[j] = world_pos[p] + world_rot[p] @ np.array(offsets[j])
            out[f, j] = world_pos[j]
    return names, 1.0 / frame_time, out


@pytest.fixture(scope="module")
def real_scene(tmp_path_factory, run_umf, tiny_model, small_corpus):
    """A valid scene file whose two agents carry real corpus motion."""
    folder = tmp_path_factory.mktemp("export")
    generated = folder / "generated.json"
    run_umf("generate", "--prompt", "two people walk", "--agents", 2, "--seconds", 2, "--seed", 1,
            "--model", tiny_model, "--out", generated, "--quiet", check_code=0)
    scene = json.loads(generated.read_text())
    clips = sorted((small_corpus / "humanml3d" / "new_joints").glob("*.npy"))[:2]
    motions = [np.load(c).astype(float) for c in clips]
    frames = min(len(m) for m in motions)
    scene["fps"] = 20.0
    for agent, motion in zip(scene["agents"], motions):
        agent["positions"] = motion[:frames].tolist()
        agent.pop("rotations_6d", None)
        agent.pop("foot_contacts", None)
    path = folder / "real.json"
    path.write_text(json.dumps(scene))
    return path, np.array([m[:frames] for m in motions])


def test_export_bvh_one_file_per_agent_returns_the_joints(run_umf, real_scene, tmp_path):
    scene, joints = real_scene
    result = run_umf("export", "--scene", scene, "--out", tmp_path / "walk.bvh", check_code=0)
    smpl_names = json.loads(pathlib.Path(scene).read_text())["joint_names"]
    files = sorted(tmp_path.glob("walk_*.bvh"))
    assert [f.name for f in files] == ["walk_agent_1.bvh", "walk_agent_2.bvh"], result.stderr
    for f, truth in zip(files, joints):
        names, fps, positions = read_bvh_world_positions(f)
        assert names[0] == "pelvis" and sorted(names) == sorted(smpl_names)
        assert fps == pytest.approx(20.0, rel=1e-6)
        # The file lists joints depth first; put them back in SMPL order.
        positions = positions[:, [names.index(n) for n in smpl_names]]
        error = np.linalg.norm(positions - truth, axis=-1)
        # Rest bone lengths are kept exactly and the feet are locked, so the
        # joints move a little; the motion itself must come back.
        assert error.mean() < 0.02, f"{f.name}: mean joint error {error.mean():.4f} m"


def test_export_fbx_and_gltf_have_their_formats(run_umf, real_scene, tmp_path):
    scene, _ = real_scene
    for name, magic in (("scene.fbx", b"Kaydara FBX Binary  \x00"), ("scene.glb", b"glTF")):
        run_umf("export", "--scene", scene, "--out", tmp_path / name, check_code=0)
        assert (tmp_path / name).read_bytes().startswith(magic)
    run_umf("export", "--scene", scene, "--out", tmp_path / "scene.gltf", check_code=0)
    gltf = json.loads((tmp_path / "scene.gltf").read_text())
    assert len(gltf["skins"]) == 2 and gltf["animations"]


def test_generate_writes_every_format(run_umf, tiny_model, tmp_path):
    for name in ("a.fbx", "a.glb", "a.bvh"):
        run_umf("generate", "--prompt", "a person waves", "--agents", 2, "--seconds", 2, "--seed", 4,
                "--model", tiny_model, "--out", tmp_path / name, "--quiet", check_code=0)
    assert (tmp_path / "a.fbx").stat().st_size > 1000
    assert sorted(p.name for p in tmp_path.glob("a_*.bvh")) == ["a_agent_1.bvh", "a_agent_2.bvh"]


@pytest.mark.skipif(not CMU_BVH.exists(), reason="assimp-testmodels not installed")
def test_retarget_onto_cmu_skeleton(run_umf, real_scene, tmp_path):
    scene, joints = real_scene
    out = tmp_path / "cmu.bvh"
    run_umf("export", "--scene", scene, "--out", out, "--rig", CMU_BVH, "--map", "cmu", check_code=0)
    names, _, positions = read_bvh_world_positions(tmp_path / "cmu_agent_1.bvh")
    assert "LeftUpLeg" in names and "RightForeArm" in names
    # The CMU body is shorter: the pelvis travels the source's path scaled, on the ground.
    travel = np.linalg.norm(positions[-1, 0, [0, 2]] - positions[0, 0, [0, 2]])
    source_travel = np.linalg.norm(joints[0, -1, 0, [0, 2]] - joints[0, 0, 0, [0, 2]])
    assert travel == pytest.approx(source_travel, rel=0.25, abs=0.05)
    feet = positions[:, [names.index("LeftToeBase"), names.index("RightToeBase")], 1]
    assert np.median(feet.min(axis=1)) < 0.1


def test_bad_exports_fail_clearly_and_write_nothing(run_umf, real_scene, tmp_path):
    scene, _ = real_scene
    cases = [
        (("--out", tmp_path / "x.bvh", "--rig", tmp_path / "missing.fbx"), 3, "missing.fbx"),
        (("--out", tmp_path / "x.bvh", "--rig", CMU_BVH, "--map", "no-such-preset"), 2, "no-such-preset"),
        (("--out", tmp_path / "x.abc"), 2, ".abc"),
        (("--out", tmp_path / "x.bvh", "--format", "fbx"), 2, "--format"),
        (("--out", tmp_path / "glb.glb", "--z-up"), 2, "Y-up"),
        (("--out", tmp_path / "x.bvh", "--format", "xyz"), 2, "--format must be json, bvh, fbx, gltf or glb, got 'xyz'"),
        # Flags that would do nothing for the output are refused, not ignored.
        (("--out", tmp_path / "x.json", "--z-up", "--in-place"), 2, "--in-place, --z-up do nothing"),
        (("--out", tmp_path / "x.json", "--rig", CMU_BVH), 2, "--rig does nothing"),
        (("--out", tmp_path / "x.fbx", "--bvh-cm"), 2, "--bvh-cm does nothing"),
        (("--out", tmp_path / "x.bvh", "--map", "cmu"), 2, "--map applies with --rig only"),
    ]
    for args, code, words in cases:
        result = run_umf("export", "--scene", scene, *args)
        assert result.returncode == code, (args, result.stderr)
        assert words in result.stderr, (args, result.stderr)
    bad = json.loads(pathlib.Path(scene).read_text())
    bad["agents"][1]["positions"][3][5][1] = float("nan")
    bad_path = tmp_path / "nan.json"
    bad_path.write_text(json.dumps(bad).replace("NaN", "NaN"))
    result = run_umf("export", "--scene", bad_path, "--out", tmp_path / "nan.fbx")
    assert result.returncode == 3, result.stderr
    assert list(tmp_path.glob("x*")) == [] and not (tmp_path / "nan.fbx").exists()
    assert not list(tmp_path.glob("*.tmp*"))

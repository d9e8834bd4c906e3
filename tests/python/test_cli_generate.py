"""`umf generate` end to end: synthetic corpus -> `umf train` (a tiny model)
-> `umf generate`; the JSON scene format, determinism, and every documented
bad input."""
import json
import pathlib

import numpy as np
import pytest

CMU_BVH = pathlib.Path("/usr/share/assimp/models/BVH/01_01.bvh")


@pytest.fixture(scope="module")
def model(tiny_model):
    return tiny_model


def generate(run_umf, model, out, *extra, code=0, prompt="a person walks forward", agents=2, seconds=4, seed=7):
    return run_umf("generate", "--prompt", prompt, "--agents", agents, "--seconds", seconds, "--seed", seed,
                   "--out", out, "--model", model, "--quiet", *extra, check_code=code)


def test_scene_json_layout(run_umf, model, tmp_path):
    out = tmp_path / "scene.json"
    generate(run_umf, model, out, prompt="two people shake hands")
    scene = json.loads(out.read_text())
    assert scene["format"] == "umf-scene"
    assert len(scene["joint_names"]) == 22 and scene["joint_names"][0] == "pelvis"
    assert scene["parents"][:4] == [-1, 0, 0, 0]
    assert scene["prompt"] == "two people shake hands" and scene["seed"] == 7
    assert len(scene["agents"]) == 2
    positions = np.array([a["positions"] for a in scene["agents"]])
    assert positions.shape == (2, round(4 * scene["fps"]), 22, 3)
    assert np.isfinite(positions).all()


def test_same_seed_same_bytes_other_seed_other_motion(run_umf, model, tmp_path):
    a, b, c = tmp_path / "a.json", tmp_path / "b.json", tmp_path / "c.json"
    generate(run_umf, model, a)
    generate(run_umf, model, b)
    generate(run_umf, model, c, seed=8)
    assert a.read_bytes() == b.read_bytes()
    pa = np.array(json.loads(a.read_text())["agents"][0]["positions"])
    pc = np.array(json.loads(c.read_text())["agents"][0]["positions"])
    assert np.abs(pa - pc).max() > 0.01


def test_budgets_and_unknown_words(run_umf, model, tmp_path):
    out = tmp_path / "budget.json"
    result = generate(run_umf, model, out, "--pflow-steps", "5,2", "--sflow-steps", "3", "--guidance", "2",
                      "--sflow-guidance", "1.5", prompt="a person zorbles forward", agents=3)
    scene = json.loads(out.read_text())
    assert len(scene["agents"]) == 3
    assert "zorbles" in scene["unknown_words"]
    assert "zorbles" in result.stderr


def test_people_are_kept_apart_by_whole_body_shifts(run_umf, model, tmp_path):
    kept, raw = tmp_path / "kept.json", tmp_path / "raw.json"
    generate(run_umf, model, kept, prompt="three people stand together", agents=3)
    generate(run_umf, model, raw, "--no-keep-apart", prompt="three people stand together", agents=3)
    pk = np.array([a["positions"] for a in json.loads(kept.read_text())["agents"]])
    pr = np.array([a["positions"] for a in json.loads(raw.read_text())["agents"]])

    def closest_pelvises(p):
        return min(np.linalg.norm(p[i, :, 0, [0, 2]] - p[j, :, 0, [0, 2]], axis=0).min()
                   for i in range(len(p)) for j in range(i + 1, len(p)))

    # Two pelvis spheres of 11 cm keep the 5 cm clearance (less its 5 mm tolerance) after separation.
    assert closest_pelvises(pk) >= 0.26
    # Only whole people move, horizontally: poses relative to the pelvis and heights are the model's.
    np.testing.assert_allclose(pk - pk[:, :, :1], pr - pr[:, :, :1], atol=1e-4)
    np.testing.assert_allclose(pk[..., 1], pr[..., 1], atol=1e-5)
    if closest_pelvises(pr) < 0.2:
        assert np.abs(pk - pr).max() > 0.01


@pytest.mark.parametrize("args, needle", [
    (["--agents", "0"], "agents must be between 1 and"),
    (["--agents", "999"], "agents must be between 1 and"),
    (["--seconds", "0.1"], "seconds must be between"),
    (["--seconds", "600"], "seconds must be between"),
    (["--pflow-steps", "5"], "--pflow-steps must be LOW,HIGH"),
    (["--pflow-steps", "5 ,5"], "--pflow-steps must be LOW,HIGH with LOW >= 0 and HIGH >= 1, got '5 ,5'"),
    (["--pflow-steps", "45,5x"], "got '45,5x'"),
    (["--pflow-steps", "-1,5"], "got '-1,5'"),
    (["--pflow-steps", "5,0"], "got '5,0'"),
    (["--pflow-steps", ""], "got ''"),
    (["--sflow-steps", "0"], "S-Flow steps must lie in 1-10000, got 0"),
    (["--pflow-steps", "999999999,1"], "P-Flow steps must be LOW in 0-10000 and HIGH in 1-10000"),
    (["--guidance", "1e30"], "guidance must lie in 0-100, got 1e+30"),
    (["--seed", "-1"], "--seed: must be a whole number from 0 to 18446744073709551615, got '-1'"),
    (["--seed", "18446744073709551616"], "got '18446744073709551616'"),
    (["--threads", "-3"], "--threads"),
    (["--threads", "1000"], "--threads"),
    (["--guidance", "inf"], "guidance must lie in 0-100, got inf"),
    (["--sflow-guided-until", "0"], "S-Flow's guided part of the path must be in (0, 1], got 0"),
    (["--sflow-guided-until", "1.5"], "must be in (0, 1], got 1.5"),
    # Export problems are found before the motion is generated.
    (["--z-up", "--out-ext", ".glb"], "Y-up"),
    (["--rig", CMU_BVH, "--map", "bogus", "--out-ext", ".fbx"], "unknown bone map preset 'bogus'"),
    (["--bvh-cm", "--out-ext", ".json"], "--bvh-cm does nothing"),
])
def test_bad_arguments_exit_2_and_write_nothing(run_umf, model, tmp_path, args, needle):
    args = list(args)
    extension = ".json"
    if "--out-ext" in args:
        at = args.index("--out-ext")
        extension = args[at + 1]
        del args[at:at + 2]
    out = tmp_path / ("bad" + extension)
    if "--seconds" not in args:
        args += ["--seconds", "2"]  # within the tiny model's range, so that the case's own check answers
    # Without --quiet: a refusal before any work prints no progress.
    result = run_umf("generate", "--prompt", "a person walks", "--out", out, "--model", model, *args)
    assert result.returncode == 2, result.stderr
    assert needle in result.stderr
    assert "generate [" not in result.stderr, "refused only after generating"
    assert not list(tmp_path.iterdir())


def test_parser_errors_read_like_the_others(run_umf, model, tmp_path):
    out = tmp_path / "x.json"
    # A misspelt option is named, not reported as --out missing.
    result = run_umf("generate", "--prompt", "a person walks", "--agnets", "2")
    assert result.returncode == 2
    assert result.stderr.startswith("umf: error: unknown argument '--agnets'"), result.stderr
    result = run_umf("generate", "--prompt", "a person walks", "--seconds", "two", "--out", out, "--model", model)
    assert result.returncode == 2
    assert result.stderr.startswith("umf: error: ") and "--seconds" in result.stderr, result.stderr
    assert not out.exists()


def test_one_agent_is_one_agent(run_umf, model, tmp_path):
    out = tmp_path / "one.json"
    result = run_umf("generate", "--prompt", "a person walks", "--seconds", "2", "--out", out, "--model", model)
    assert result.returncode == 0, result.stderr
    assert ": 1 agent, " in result.stderr


def test_empty_prompt(run_umf, model, tmp_path):
    out = tmp_path / "empty.json"
    result = run_umf("generate", "--prompt", "   ", "--out", out, "--model", model, "--quiet")
    assert result.returncode == 2 and "prompt is empty" in result.stderr
    assert not out.exists()


def test_missing_and_corrupt_model_exit_3(run_umf, model, tmp_path):
    out = tmp_path / "x.json"
    result = run_umf("generate", "--prompt", "walk", "--out", out, "--model", tmp_path / "none.umf")
    assert result.returncode == 3 and "none.umf" in result.stderr
    corrupt = tmp_path / "corrupt.umf"
    corrupt.write_bytes(model.read_bytes()[:5000])
    result = run_umf("generate", "--prompt", "walk", "--out", out, "--model", corrupt)
    assert result.returncode == 3 and "corrupt.umf" in result.stderr
    assert not out.exists()


def test_archives_that_can_carry_code_are_never_read(run_umf, model, tmp_path):
    # An old model file is a zip (TorchScript) archive, whose code would run as it is read.
    import zipfile
    archive = tmp_path / "old.umf"
    with zipfile.ZipFile(archive, "w") as z:
        z.writestr("old/data.pkl", b"not read")
    out = tmp_path / "x.json"
    for args in (["model", "info", archive], ["generate", "--prompt", "walk", "--out", out, "--model", archive]):
        result = run_umf(*args)
        assert result.returncode == 3 and "can run code" in result.stderr and "old.umf" in result.stderr
    assert not out.exists()
    result = run_umf("model", "convert", "--in", archive, "--out", tmp_path / "new.umf")
    assert result.returncode == 2 and "--trusted" in result.stderr
    assert not (tmp_path / "new.umf").exists()


def test_a_flipped_weight_byte_is_refused_by_name(run_umf, model, tmp_path):
    damaged = bytearray(model.read_bytes())
    damaged[-7] ^= 0x20
    bad = tmp_path / "damaged.umf"
    bad.write_bytes(bytes(damaged))
    result = run_umf("model", "info", bad)
    assert result.returncode == 3 and "checksum mismatch" in result.stderr and "damaged.umf" in result.stderr


def test_unwritable_output_fails_before_work(run_umf, model, tmp_path):
    result = run_umf("generate", "--prompt", "walk", "--out", "/nonexistent-dir/x.json", "--model", model)
    assert result.returncode == 3 and "output folder does not exist" in result.stderr
    result = run_umf("generate", "--prompt", "walk", "--out", tmp_path / "x.bvhx", "--model", model)
    assert result.returncode == 2


def test_bench_prints_every_table_and_what_the_guided_part_saves(run_umf, model):
    result = run_umf("bench", "--model", model, "--repeats", 1, "--seconds", 2, check_code=0)
    out = result.stdout
    for line in ["Step budgets, N = 2", "  45/5/10 ", "  0/50/10 ", "Agents, budget 45/5/10", "N = 2 takes ",
                 "each further person adds, of the N = 2 time: ", "Scenes per pass, N = 2"]:
        assert line in out, (line, out)
    # The default guides S-Flow's first seven steps; the bench also times every step guided.
    assert "S-Flow guided until t = 0.70 (7 of its 10 steps evaluate both branches)" in out, out
    assert "with both branches at every step (--sflow-guided-until 1)" in out, out


def test_bench_apart_reports_every_group_size_the_model_holds(run_umf, model):
    # Figures, not pass/fail: each group size gets a row whose scene counts add up.
    result = run_umf("bench-apart", "--model", model, "--seeds", 1, "--seconds", 2, check_code=0)
    rows = [line.split() for line in result.stdout.splitlines() if line.strip()[:2].strip().isdigit()]
    sizes = [int(r[0]) for r in rows]
    assert sizes[0] == 2 and sizes == sorted(sizes) and len(sizes) >= 3
    for r in rows:
        assert r[1:4] == [r[1], "/", "1"] and r[1] in ("0", "1")  # settled: 0 or 1 of 1 scene
    assert run_umf("bench-apart", "--model", model, "--seeds", 0).returncode != 0  # at least one scene per size

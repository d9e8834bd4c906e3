"""`umf data synth|check|bvh` end to end: the real binary on real files."""
import filecmp
import pathlib

import numpy as np

CMU_CLIP = "/usr/share/assimp/models/BVH/01_01.bvh"


def test_synth_writes_the_real_formats(small_corpus):
    hml = small_corpus / "humanml3d"
    ids = (hml / "train.txt").read_text().split()
    assert ids, "train split is empty"
    joints = np.load(hml / "new_joints" / f"{ids[0]}.npy")
    vecs = np.load(hml / "new_joint_vecs" / f"{ids[0]}.npy")
    assert joints.ndim == 3 and joints.shape[1:] == (22, 3) and joints.dtype == np.float32
    assert vecs.shape == (joints.shape[0] - 1, 263)
    caption_lines = (hml / "texts" / f"{ids[0]}.txt").read_text().strip().splitlines()
    assert len(caption_lines) >= 3
    for line in caption_lines:
        text, tokens, start, end = line.split("#")
        assert text and "/" in tokens
        float(start), float(end)
    assert np.load(hml / "Mean.npy").shape == (263,)

    ih = small_corpus / "interhuman"
    pair_ids = (ih / "split" / "train.txt").read_text().split()
    p1 = np.load(ih / "motions_processed" / "person1" / f"{pair_ids[0]}.npy")
    p2 = np.load(ih / "motions_processed" / "person2" / f"{pair_ids[0]}.npy")
    assert p1.shape == p2.shape and p1.shape[1] == 262
    assert (ih / "annots" / f"{pair_ids[0]}.txt").read_text().strip()
    group_ids = (small_corpus / "groups" / "split" / "test.txt").read_text().split()
    assert len(group_ids) == 4
    people = sorted((small_corpus / "groups" / "motions_processed").glob("person*"))
    assert len(people) >= 3


def test_synth_is_reproducible_from_the_seed(tmp_path, run_umf, small_corpus):
    again = tmp_path / "again"
    run_umf("data", "synth", "--out", again, "--seed", 3, "--singles", 80, "--pairs", 40, "--groups", 4,
            check_code=0)
    ids = (small_corpus / "humanml3d" / "train.txt").read_text().split()[:5]
    for i in ids:
        rel = pathlib.Path("humanml3d") / "new_joints" / f"{i}.npy"
        assert filecmp.cmp(small_corpus / rel, again / rel, shallow=False), rel
    other = tmp_path / "other"
    run_umf("data", "synth", "--out", other, "--seed", 4, "--singles", 80, "--pairs", 40, "--groups", 4,
            check_code=0)
    rel = pathlib.Path("humanml3d") / "new_joints" / f"{ids[0]}.npy"
    if (other / rel).exists():
        assert not filecmp.cmp(small_corpus / rel, other / rel, shallow=False)


def test_synth_train_groups_go_to_the_train_split(tmp_path, run_umf, small_corpus):
    out = tmp_path / "with-train-groups"
    run_umf("data", "synth", "--out", out, "--seed", 3, "--singles", 80, "--pairs", 40, "--groups", 4,
            "--train-groups", 2, check_code=0)
    split = out / "groups" / "split"
    assert (split / "test.txt").read_text().split() == ["1", "2", "3", "4"]
    assert (split / "train.txt").read_text().split() == ["5", "6"]
    import json
    stats = json.loads((out / "stats.json").read_text())
    assert stats["train_groups"] == 2
    # samples/train_default.sh reads the caption set's version to tell a current corpus from an older one.
    recipe = (pathlib.Path(__file__).resolve().parents[2] / "samples" / "train_default.sh").read_text()
    assert f'"captions_version": {stats["captions_version"]}' in recipe
    # The evaluation's group scenes are those of the corpus without train groups.
    for person in sorted((small_corpus / "groups" / "motions_processed").glob("person*")):
        for scene in person.glob("*.npy"):
            rel = scene.relative_to(small_corpus)
            assert filecmp.cmp(scene, out / rel, shallow=False), rel
    bad = run_umf("data", "synth", "--out", tmp_path / "bad", "--train-groups", -1)
    assert bad.returncode == 2 and "--train-groups: must be at least 0, got -1" in bad.stderr
    assert not (tmp_path / "bad").exists()
    bad = run_umf("data", "synth", "--out", tmp_path / "bad", "--threads", 0)
    assert bad.returncode == 2 and "--threads: Value 0 not in range 1 to 256" in bad.stderr
    assert not (tmp_path / "bad").exists()


def test_check_passes_on_the_corpus(run_umf, small_corpus, tmp_path):
    report = tmp_path / "report.json"
    result = run_umf("data", "check", small_corpus, "--json", report, check_code=0)
    assert result.stdout.count("all physical checks pass") == 3, result.stdout
    import json
    figures = json.loads(report.read_text())
    assert figures["humanml3d"]["bone_drift_mean_mm"] < 1.0
    assert figures["interhuman"]["foot_slide_cm_per_contact_frame"] < 1.0
    assert figures["interhuman"]["ground_penetration_mean_cm"] < 2.0
    assert figures["groups"]["people"] >= 12


def test_check_reports_a_missing_folder(run_umf, tmp_path):
    result = run_umf("data", "check", tmp_path / "nope", check_code=3)
    assert "nope" in result.stderr and "no such" in result.stderr


def test_check_names_a_truncated_file(run_umf, small_corpus, tmp_path):
    import shutil
    broken = tmp_path / "broken"
    shutil.copytree(small_corpus / "interhuman", broken)
    pair_id = (broken / "split" / "train.txt").read_text().split()[0]
    victim = broken / "motions_processed" / "person2" / f"{pair_id}.npy"
    victim.write_bytes(victim.read_bytes()[:200])
    result = run_umf("data", "check", broken, check_code=3)
    assert str(victim) in result.stderr or f"person2/{pair_id}.npy" in result.stderr, result.stderr
    assert "truncated" in result.stderr


def test_bvh_from_cmu_and_corpus(run_umf, small_corpus, tmp_path):
    out = tmp_path / "cmu.bvh"
    run_umf("data", "bvh", "--clip", CMU_CLIP, "--out", out, check_code=0)
    text = out.read_text()
    assert text.startswith("HIERARCHY") and "MOTION" in text and "pelvis" in text
    clip_id = (small_corpus / "humanml3d" / "train.txt").read_text().split()[0]
    out2 = tmp_path / "single.bvh"
    run_umf("data", "bvh", "--clip", small_corpus / "humanml3d" / "new_joints" / f"{clip_id}.npy", "--out", out2,
            check_code=0)
    assert out2.read_text().startswith("HIERARCHY")


def test_bvh_bad_input_leaves_nothing(run_umf, tmp_path):
    bad = tmp_path / "bad.bvh"
    bad.write_text("HIERARCHY\nROOT Hips\n{\n OFFSET 0 0 0\n CHANNELS 6 Xposition\n")
    out = tmp_path / "out.bvh"
    result = run_umf("data", "bvh", "--clip", bad, "--out", out)
    assert result.returncode == 3, result.stderr
    assert "bad.bvh" in result.stderr
    assert not out.exists()

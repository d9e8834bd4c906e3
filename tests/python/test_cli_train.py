"""`umf train` options that the shared tiny model does not exercise."""
import json
import pathlib

ROOT = pathlib.Path(__file__).resolve().parents[2]

TINY = ["--config", ROOT / "tests" / "fixtures" / "tiny_model_config.json", "--vae-batch", 4, "--flow-batch", 4,
        "--threads", 1, "--quiet"]


def test_bf16_precision_is_recorded_and_kept_on_resume(run_umf, small_corpus, tmp_path):
    model = tmp_path / "bf16.umf"
    work = tmp_path / "work"
    run_umf("train", "--data", small_corpus, "--work", work, "--out", model, "--stages", "vae", "--vae-steps", 4,
            "--precision", "bf16", *TINY, check_code=0)
    info = json.loads(run_umf("model", "info", model, check_code=0).stdout)
    assert info["training"]["precision"] == "bf16"
    # Resumed without the flag (its run had finished), the model is rewritten with the run's own precision.
    model.unlink()
    run_umf("train", "--data", small_corpus, "--work", work, "--out", model, "--stages", "vae", "--vae-steps", 4,
            "--resume", *TINY, check_code=0)
    assert json.loads(run_umf("model", "info", model, check_code=0).stdout)["training"]["precision"] == "bf16"


def test_unknown_precision_exits_2_and_writes_nothing(run_umf, small_corpus, tmp_path):
    model = tmp_path / "fp16.umf"
    result = run_umf("train", "--data", small_corpus, "--work", tmp_path / "work", "--out", model,
                     "--precision", "fp16", *TINY)
    assert result.returncode == 2, result.stderr
    assert "--precision" in result.stderr
    assert not model.exists() and not (tmp_path / "work").exists()

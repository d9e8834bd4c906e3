"""Shared fixtures: the umf binary under test (UMF_BIN, default build/bin/umf)."""
import os
import pathlib
import subprocess

import pytest

ROOT = pathlib.Path(__file__).resolve().parents[2]


@pytest.fixture(scope="session")
def umf_bin():
    path = pathlib.Path(os.environ.get("UMF_BIN", ROOT / "build" / "bin" / "umf"))
    if not path.exists():
        pytest.fail(f"umf binary not found at {path}; build first or set UMF_BIN")
    return str(path)


@pytest.fixture(scope="session")
def run_umf(umf_bin):
    def run(*args, check_code=None):
        result = subprocess.run([umf_bin, *map(str, args)], capture_output=True, text=True, timeout=600)
        if check_code is not None:
            assert result.returncode == check_code, (
                f"umf {' '.join(map(str, args))} exited {result.returncode}\n"
                f"stdout:\n{result.stdout}\nstderr:\n{result.stderr}")
        return result
    return run


@pytest.fixture(scope="session")
def small_corpus(tmp_path_factory, run_umf):
    out = tmp_path_factory.mktemp("corpus")
    run_umf("data", "synth", "--out", out, "--seed", 3, "--singles", 80, "--pairs", 40, "--groups", 4,
            check_code=0)
    return out


@pytest.fixture(scope="session")
def tiny_model(tmp_path_factory, run_umf, small_corpus):
    """A tiny model trained here on the small corpus: the CLI's behaviour
    (format, determinism, errors) does not depend on the model's quality."""
    work = tmp_path_factory.mktemp("tiny-model")
    model = work / "tiny.umf"
    run_umf("train", "--data", small_corpus, "--work", work / "train", "--out", model,
            "--config", ROOT / "tests" / "fixtures" / "tiny_model_config.json",
            "--vae-steps", 30, "--pflow-steps", 30, "--sflow-steps", 30, "--vae-batch", 8, "--flow-batch", 8,
            "--threads", 1, "--quiet", check_code=0)
    return model

"""`umf evaluator train|check`, `umf eval` and samples/eval_report.py end to end
on a tiny model and a small corpus: files, table shapes, exit codes. The
figures themselves mean nothing at this size; docs/RESULTS.md has the real ones."""
import csv
import json
import pathlib
import subprocess

import pytest

ROOT = pathlib.Path(__file__).resolve().parents[2]
REPORT = ROOT / "samples" / "eval_report.py"


@pytest.fixture(scope="module")
def evaluator(tmp_path_factory, run_umf, small_corpus):
    work = tmp_path_factory.mktemp("evaluator")
    out = work / "tiny.umfe"
    run_umf("evaluator", "train", "--data", small_corpus, "--work", work / "train", "--out", out,
            "--steps", 40, "--batch", 8, "--threads", 1, "--quiet", check_code=0)
    return out


@pytest.fixture(scope="module")
def report(tmp_path_factory, run_umf, tiny_model, evaluator, small_corpus):
    out = tmp_path_factory.mktemp("eval")
    result = run_umf("eval", "--model", tiny_model, "--evaluator", evaluator, "--data", small_corpus,
                     "--split", "all", "--replications", 2, "--batch-singles", 8, "--batch-pairs", 8,
                     "--mm-prompts", 2, "--mm-samples", 3, "--pflow-steps", "2,2", "--sflow-steps", 2,
                     "--label", "tiny", "--threads", 1, "--json", out / "r.json", "--csv", out / "r.csv",
                     "--quiet", check_code=0)
    return out, result.stdout


def test_evaluator_check_prints_both_sets(run_umf, evaluator, small_corpus):
    result = run_umf("evaluator", "check", evaluator, "--data", small_corpus, "--split", "all",
                     "--replications", 2, "--batch-singles", 8, "--batch-pairs", 8, check_code=0)
    assert "Evaluator on real single people" in result.stdout
    assert "Evaluator on real pairs" in result.stdout
    assert "shuffled captions" in result.stdout


def test_eval_writes_table_json_and_csv(report):
    out, stdout = report
    for title in ("Text to motion, one person", "Text to motion, two people", "Physical metrics", "How near two people come",
                  "Group scenes"):
        assert title in stdout
    data = json.loads((out / "r.json").read_text())
    assert [t["name"] for t in data["tables"]] == ["text_single", "text_pair", "physics", "pair_spacing", "groups"]
    pair = data["tables"][1]
    assert [r["label"] for r in pair["rows"]] == ["Ground Truth", "tiny"]
    assert pair["rows"][0]["values"]["MultiModality"] is None
    assert 0.0 <= pair["rows"][1]["values"]["R-top1"]["mean"] <= pair["rows"][1]["values"]["R-top3"]["mean"] <= 1.0
    with open(out / "r.csv", newline="") as f:
        rows = list(csv.DictReader(f))
    assert {r["table"] for r in rows} == {"text_single", "text_pair", "physics", "pair_spacing", "groups"}
    fid = [r for r in rows if r["table"] == "text_pair" and r["row"] == "tiny" and r["column"] == "FID"]
    assert len(fid) == 1 and float(fid[0]["mean"]) >= 0.0


def test_report_script_makes_markdown_and_plots(report, tmp_path):
    out, _ = report
    md = subprocess.run(["/usr/bin/python3", REPORT, "markdown", out / "r.json", "--tables", "text_pair"],
                        capture_output=True, text=True, check=True).stdout
    assert "| Ground Truth |" in md and "| tiny |" in md and "Physical" not in md
    png = tmp_path / "groups.png"
    subprocess.run(["/usr/bin/python3", REPORT, "plot-groups", out / "r.json", "--out", png], check=True)
    assert png.read_bytes()[:8] == b"\x89PNG\r\n\x1a\n"
    bad = subprocess.run(["/usr/bin/python3", REPORT, "markdown", tmp_path / "absent.json"], capture_output=True)
    assert bad.returncode == 3


def test_training_curves_plot(evaluator, tmp_path):
    png = tmp_path / "curves.png"
    subprocess.run(["/usr/bin/python3", REPORT, "plot-curves", evaluator.parent / "train", "--out", png], check=True)
    assert png.read_bytes()[:4] == b"\x89PNG"


def test_eval_errors(run_umf, tiny_model, evaluator, small_corpus, tmp_path):
    base = ["eval", "--model", tiny_model, "--data", small_corpus, "--split", "all", "--replications", 1]
    # A missing evaluator or model file is a data error (3); bad options are usage errors (2).
    assert run_umf(*base, "--evaluator", tmp_path / "absent.umfe").returncode == 3
    assert run_umf("eval", "--model", tmp_path / "absent.umf", "--evaluator", evaluator, "--data",
                   small_corpus).returncode == 3
    assert run_umf(*base, "--evaluator", evaluator, "--sets", "triples").returncode == 2
    assert run_umf(*base, "--evaluator", evaluator, "--pflow-steps", "five").returncode == 2
    # The same strict LOW,HIGH as `umf generate`: no spaces, signs or trailing text.
    for steps in ["5 ,5", "45,5x", "-1,5", "5,0"]:
        result = run_umf(*base, "--evaluator", evaluator, "--pflow-steps", steps)
        assert result.returncode == 2 and f"--pflow-steps must be LOW,HIGH with LOW >= 0 and HIGH >= 1, got '{steps}'" in result.stderr
    # An output folder that does not exist fails before any work, and nothing is written.
    result = run_umf(*base, "--evaluator", evaluator, "--json", tmp_path / "no" / "r.json")
    assert result.returncode == 3 and "output folder" in result.stderr
    # Too few clips for one R-precision batch.
    assert run_umf(*base, "--evaluator", evaluator, "--sets", "pair", "--batch-pairs", 5000).returncode == 2

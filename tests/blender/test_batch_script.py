"""samples/blender_batch.py end to end (run with /usr/bin/python3).

    python3 test_batch_script.py BLENDER BATCH_SCRIPT MODEL OUT_DIR

Checks: a good prompts file renders one non-blank still per job (pixel
variance read back with bpy.data.images.load) and writes the FBX and
per-agent BVH files, exit code 0; running it again skips every job and
rewrites nothing; a file with a blank line still does its good line and
exits non-zero naming the bad line; a bogus --model makes every job fail
with the model's path in the report and a non-zero exit code. Bad arguments
(no such prompts file, a folder as prompts file, an --out that cannot be
made, neither --render nor --export) give one line, exit code 1 and no
output folder. --threads N is taken (the log names it). The README's
command, run from the repository root without $UMF_PYTHON_PATH, finds the
module of a build in build/ (checked when that is the module under test).
"""
import json
import os
import shutil
import subprocess
import sys

BLENDER_FLAGS = ["-b", "--factory-startup", "--python-exit-code", "1"]

VARIANCE_CHECK = """
import bpy, json, sys
out = {}
for path in json.loads(sys.argv[sys.argv.index('--') + 1]):
    image = bpy.data.images.load(path)
    px = list(image.pixels)
    lum = [0.3 * px[i] + 0.59 * px[i + 1] + 0.11 * px[i + 2] for i in range(0, len(px), 4)]
    mean = sum(lum) / len(lum)
    out[path] = [image.size[0], image.size[1], sum((v - mean) ** 2 for v in lum) / len(lum)]
print('VARIANCE ' + json.dumps(out))
"""


def run_batch(blender, script, *args, cwd=None, env=None):
    cmd = [blender, *BLENDER_FLAGS, "-P", script, "--", *map(str, args)]
    result = subprocess.run(cmd, capture_output=True, text=True, timeout=900, cwd=cwd, env=env)
    log = "\n".join(line for line in result.stdout.splitlines() if line.startswith("batch:"))
    print(f"$ {' '.join(cmd[-len(args) - 1:])}\n  exit {result.returncode}\n{log}")
    return result.returncode, result.stdout + result.stderr


def main():
    blender, script, model, out = sys.argv[1:5]
    shutil.rmtree(out, ignore_errors=True)
    os.makedirs(out)
    good = os.path.join(out, "good.txt")
    with open(good, "w") as f:
        f.write("# a comment line\ntwo people walk together\na person waves\n")
    images = os.path.join(out, "images")
    check_bad_arguments(blender, script, good, out)
    common = ["--agents", 2, "--seconds", 2.0, "--quality", "fast", "--model", model, "--threads", 1]
    code, log = run_batch(blender, script, "--prompts", good, "--out", images, "--render", "--export", "fbx,bvh",
                          *common)
    assert code == 0 and "backend module, 1 threads" in log, log
    jobs = ["002_two_people_walk_together", "003_a_person_waves"]
    for job in jobs:
        for suffix in (".png", ".fbx", "_agent_1.bvh", "_agent_2.bvh"):
            assert os.path.isfile(os.path.join(images, job + suffix)), (job, suffix, os.listdir(images))
    pngs = [os.path.join(images, job + ".png") for job in jobs]
    check = subprocess.run([blender, *BLENDER_FLAGS, "--python-expr", VARIANCE_CHECK, "--", json.dumps(pngs)],
                           capture_output=True, text=True, timeout=300)
    line = next(l for l in check.stdout.splitlines() if l.startswith("VARIANCE "))
    for path, (w, h, variance) in json.loads(line[len("VARIANCE "):]).items():
        print(f"  {os.path.basename(path)}: {w}x{h}, luminance variance {variance:.5f}")
        assert (w, h) == (320, 240) and variance > 1e-3, (path, w, h, variance)

    mtimes = {p: os.path.getmtime(p) for p in pngs}
    code, log = run_batch(blender, script, "--prompts", good, "--out", images, "--render", "--export", "fbx,bvh",
                          *common)
    assert code == 0 and log.count("skip ") == 2, log
    assert all(os.path.getmtime(p) == t for p, t in mtimes.items())

    bad = os.path.join(out, "bad.txt")
    with open(bad, "w") as f:
        f.write("a person jumps\n   \n")
    code, log = run_batch(blender, script, "--prompts", bad, "--out", os.path.join(out, "bad"), "--export", "fbx",
                          *common)
    assert code != 0 and "line 2: FAILED" in log, log
    assert os.path.isfile(os.path.join(out, "bad", "001_a_person_jumps.fbx"))

    bogus = os.path.join(out, "bogus_model.umf")
    code, log = run_batch(blender, script, "--prompts", good, "--out", os.path.join(out, "bogus"), "--export",
                          "fbx", "--agents", 1, "--seconds", 2, "--model", bogus)
    assert code != 0 and "bogus_model.umf" in log and "0 done" in log, log
    check_readme_command(blender, script, out, common)
    print("batch script: all checks passed")


def check_bad_arguments(blender, script, good, out):
    """One "batch:" line, exit code 1, no traceback, and the --out folder not made."""
    not_a_folder = os.path.join(good, "out")  # under a file
    for label, prompts, out_dir, extra in (
            ("missing prompts file", os.path.join(out, "no_such.txt"), os.path.join(out, "e1"), ["--export", "fbx"]),
            ("prompts file is a folder", out, os.path.join(out, "e2"), ["--export", "fbx"]),
            ("--out cannot be made", good, not_a_folder, ["--export", "fbx"]),
            ("nothing to write", good, os.path.join(out, "e3"), [])):
        code, log = run_batch(blender, script, "--prompts", prompts, "--out", out_dir, *extra)
        lines = [line for line in log.splitlines() if line.startswith("batch:")]
        assert code == 1 and len(lines) == 1 and "Traceback" not in log, (label, log)
        assert not os.path.exists(out_dir), (label, out_dir)
        print(f"  {label}: {lines[0]}")


def check_readme_command(blender, script, out, common):
    """As README writes it: from the repository root, no $UMF_PYTHON_PATH."""
    repo = os.path.dirname(os.path.dirname(os.path.abspath(script)))
    build_python = os.path.join(repo, "build", "python")
    if os.path.realpath(os.environ.get("UMF_PYTHON_PATH", "")) != os.path.realpath(build_python):
        print(f"README command: the module under test is not {build_python}, skipped")
        return
    prompts = os.path.join(out, "one.txt")
    with open(prompts, "w") as f:
        f.write("a person jumps\n")
    out_dir = os.path.join(out, "readme")
    # Blender takes the working folder from $PWD, as a shell sets it.
    env = {**{k: v for k, v in os.environ.items() if k != "UMF_PYTHON_PATH"}, "PWD": repo}
    code, log = run_batch(blender, "samples/blender_batch.py", "--prompts", prompts, "--out", out_dir,
                          "--export", "bvh", *common, cwd=repo, env=env)
    assert code == 0 and "backend module" in log, log
    assert os.path.isfile(os.path.join(out_dir, "001_a_person_jumps_agent_2.bvh")), os.listdir(out_dir)
    print("README command: runs without $UMF_PYTHON_PATH")


main()

"""samples/blender_batch.py end to end (run with /usr/bin/python3).

    python3 test_batch_script.py BLENDER BATCH_SCRIPT MODEL OUT_DIR

Checks: a good prompts file renders one non-blank still per job (pixel
variance read back with bpy.data.images.load) and writes the FBX and
per-agent BVH files, exit code 0; running it again skips every job and
rewrites nothing; a file with a blank line still does its good line and
exits non-zero naming the bad line; a bogus --model makes every job fail
with the model's path in the report and a non-zero exit code.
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


def run_batch(blender, script, *args):
    cmd = [blender, *BLENDER_FLAGS, "-P", script, "--", *map(str, args)]
    result = subprocess.run(cmd, capture_output=True, text=True, timeout=900)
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
    common = ["--agents", 2, "--seconds", 2.0, "--quality", "fast", "--model", model]
    code, log = run_batch(blender, script, "--prompts", good, "--out", images, "--render", "--export", "fbx,bvh",
                          *common)
    assert code == 0, log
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
    print("batch script: all checks passed")


main()

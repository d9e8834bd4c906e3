#!/usr/bin/env bash
# The main job: installs what is missing, builds, and runs the product on its
# embedded default model: the brief's prompt for three people, written as a
# scene JSON, one BVH per person, one FBX and one GLB under out/demo/ (open
# them in Blender: File > Import > FBX / glTF / Motion Capture (.bvh)).
set -euo pipefail
cd "$(dirname "$0")/.."
bash scripts/install-deps.sh
bash scripts/build.sh
umf=build/bin/umf
out=out/demo
mkdir -p "$out"
prompt="two people shake hands, then a third walks up and waves"
"$umf" generate --prompt "$prompt" --agents 3 --seconds 8 --seed 1 --out "$out/scene.json"
for format in bvh fbx glb; do
  "$umf" export --scene "$out/scene.json" --out "$out/scene.$format"
done
"$umf" export --scene "$out/scene.json" --rig /usr/share/assimp/models/BVH/01_01.bvh --map cmu --out "$out/cmu-rig.bvh"
echo "prompt: $prompt"
ls -l "$out"

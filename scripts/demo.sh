#!/usr/bin/env bash
# The main job: installs what is missing, builds, and runs the product on its
# embedded defaults. Until a default model is embedded that is the synthetic
# choreography corpus: a sample is generated, checked for physical validity,
# and clips are written as BVH files under out/ that Blender (File > Import >
# BVH) or any BVH viewer opens.
set -euo pipefail
cd "$(dirname "$0")/.."
bash scripts/install-deps.sh
bash scripts/build.sh
umf=build/bin/umf
out=out
mkdir -p "$out"
"$umf" data synth --out "$out/corpus-sample" --seed 1 --singles 400 --pairs 100 --groups 10
"$umf" data check "$out/corpus-sample"
first_single=$(head -n 1 "$out/corpus-sample/humanml3d/train.txt")
"$umf" data bvh --clip "$out/corpus-sample/humanml3d/new_joints/$first_single.npy" --out "$out/single-$first_single.bvh"
echo "caption: $(head -n 1 "$out/corpus-sample/humanml3d/texts/$first_single.txt" | cut -d'#' -f1)"
"$umf" data bvh --clip /usr/share/assimp/models/BVH/01_01.bvh --out "$out/cmu-01_01-smpl22.bvh"
echo "wrote $out/single-$first_single.bvh and $out/cmu-01_01-smpl22.bvh"

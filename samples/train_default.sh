#!/usr/bin/env bash
# The recipe of the embedded default model: generate the synthetic corpus
# (seed 1), then train every stage of the small preset on 2 CPU threads
# (UMF_TRAIN_THREADS=1 is steadier when other work shares the machine).
# Re-running continues an interrupted run exactly (checkpoint + --resume).
#
#   bash samples/train_default.sh [WORK_DIR]
#
# Writes WORK_DIR/corpus, WORK_DIR/train (checkpoint.pt, loss_*.csv) and
# WORK_DIR/umf-default.umf; copy the latter to samples/models/ to embed it.
set -euo pipefail
cd "$(dirname "$0")/.."
work=${1:-out/default-model}
umf=build/bin/umf
[ -x "$umf" ] || bash scripts/build.sh
mkdir -p "$work"
if [ ! -f "$work/corpus/stats.json" ]; then
  rm -rf "$work/corpus"
  "$umf" data synth --out "$work/corpus" --seed 1 --singles 20000 --pairs 8000 --groups 200 --threads 2
fi
resume=()
[ -f "$work/train/checkpoint.pt" ] && resume=(--resume)
"$umf" train --data "$work/corpus" --work "$work/train" --out "$work/umf-default.umf" \
  --preset small --seed 1 --threads "${UMF_TRAIN_THREADS:-2}" \
  --vae-steps 2200 --vae-batch 32 --vae-lr 2e-4 \
  --pflow-steps 3200 --sflow-steps 1600 --flow-batch 64 --flow-lr 2e-4 \
  --checkpoint-every 100 "${resume[@]}"

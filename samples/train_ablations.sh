#!/usr/bin/env bash
# Trains the rows of the ablation table (docs/RESULTS.md, the paper's Table 5
# plus its single-stage P-Flow) with one reduced budget shared by every row.
# All rows reuse the default model's VAE, so they differ only in the flow
# stages:
#   full                 P-Flow (K = 2) and S-Flow as the default recipe, reduced steps
#   pflow_k1             P-Flow with one stage (plain rectified flow), S-Flow as full
#   shared_transformer   S-Flow runs P-Flow's transformer (fine-tuned from full's P-Flow)
#   no_context_adapter   C is the previous agent's latent itself
#   no_recon_loss        the context-reconstruction path and L_recon are dropped
#   noise_free_path      both: a direct action -> reaction flow
# Rows that only change S-Flow start from full's P-Flow and text encoder.
#
# Usage: samples/train_ablations.sh [ROW ...]   (default: all rows, in the order
# above). Rows land in $UMF_ABLATION_WORK (default out/ablations). Resumable:
# run it again after an interruption and it continues where it stopped. Two
# runs may share the work on two cores when they name different rows (full
# first: the S-Flow rows start from it).
# UMF_TRAIN_THREADS (default 1) sets the CPU threads; UMF_ABLATION_PFLOW_STEPS
# and UMF_ABLATION_SFLOW_STEPS the budget (defaults 400 and 150 steps).
set -euo pipefail
cd "$(dirname "$0")/.."
work=${UMF_ABLATION_WORK:-out/ablations}
umf=build/bin/umf
corpus=${UMF_CORPUS:-out/default-model/corpus}
base=${UMF_BASE_MODEL:-samples/models/umf-default.umf}
pflow_steps=${UMF_ABLATION_PFLOW_STEPS:-400}
sflow_steps=${UMF_ABLATION_SFLOW_STEPS:-150}
threads=${UMF_TRAIN_THREADS:-1}
[ -x "$umf" ] || bash scripts/build.sh
[ -f "$corpus/stats.json" ] || "$umf" data synth --out "$corpus" --seed 1 --singles 20000 --pairs 8000 --groups 200 --threads 2
mkdir -p "$work"

train_row() {  # name stages init_model
  local name=$1 stages=$2 init=$3
  local out="$work/$name.umf" run="$work/$name"
  if [ -f "$out" ]; then echo "== $name: $out exists, skipped"; return; fi
  local resume=()
  [ -f "$run/checkpoint.pt" ] && resume=(--resume)
  echo "== $name: training $stages from $init"
  "$umf" train --data "$corpus" --work "$run" --out "$out" --init-from "$init" --stages "$stages" \
    --preset small --config "samples/ablations/$name.json" --seed 1 --threads "$threads" \
    --pflow-steps "$pflow_steps" --sflow-steps "$sflow_steps" --flow-batch 64 --flow-lr 2e-4 \
    --checkpoint-every 50 "${resume[@]}"
}

rows=("$@")
[ ${#rows[@]} -eq 0 ] && rows=(full pflow_k1 no_recon_loss noise_free_path no_context_adapter shared_transformer)
for row in "${rows[@]}"; do
  case $row in
    full | pflow_k1) train_row "$row" pflow,sflow "$base" ;;
    no_recon_loss | noise_free_path | no_context_adapter | shared_transformer)
      [ -f "$work/full.umf" ] || train_row full pflow,sflow "$base"
      train_row "$row" sflow "$work/full.umf" ;;
    *) echo "unknown ablation row '$row'" >&2; exit 2 ;;
  esac
done
echo "all ablation rows are in $work"

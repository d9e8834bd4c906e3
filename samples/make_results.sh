#!/usr/bin/env bash
# Regenerates every figure of docs/RESULTS.md: the evaluator (trained if
# missing), its sanity check, Table 1 for the default model, the step-budget
# table (Table 4), the ablation table (Table 5; rows from
# samples/train_ablations.sh), the group-scene plot and the training curves.
# Reports land in out/results/ as JSON, CSV and text; the Markdown tables are
# printed by samples/eval_report.py from the JSON.
#
# Usage: samples/make_results.sh [PART ...]   PART: evaluator check table1 table4 table5 plots
# (default: all). Every part is skipped when its report exists; delete it to redo.
# (table1 also writes as_generated: the same model as `umf generate` returns it, solved and kept apart)
# Sizes are set for one CPU core; UMF_EVAL_REPLICATIONS etc. below override them.
set -euo pipefail
cd "$(dirname "$0")/.."
umf=build/bin/umf
corpus=${UMF_CORPUS:-out/default-model/corpus}
model=${UMF_MODEL:-samples/models/umf-default.umf}
evaluator=${UMF_EVALUATOR:-samples/models/umf-evaluator.umfe}
out=out/results
threads=${UMF_EVAL_THREADS:-1}
reps=${UMF_EVAL_REPLICATIONS:-4}
ablation_reps=${UMF_ABLATION_REPLICATIONS:-2}
singles=${UMF_EVAL_SINGLES:-480}
pairs=${UMF_EVAL_PAIRS:-384}
ablation_pairs=${UMF_ABLATION_PAIRS:-288}
ablation_groups=${UMF_ABLATION_GROUPS:-100}
parts=("$@")
[ ${#parts[@]} -eq 0 ] && parts=(evaluator check table1 table4 table5 plots)
[ -x "$umf" ] || bash scripts/build.sh
mkdir -p "$out"
want() { local p; for p in "${parts[@]}"; do [ "$p" = "$1" ] && return 0; done; return 1; }

eval_run() {  # name model label extra-args...
  local name=$1 m=$2 label=$3
  shift 3
  if [ -f "$out/$name.json" ]; then echo "== $name: exists, skipped"; return; fi
  echo "== $name"
  "$umf" eval --model "$m" --evaluator "$evaluator" --data "$corpus" --split test --label "$label" \
    --threads "$threads" --json "$out/$name.json" --csv "$out/$name.csv" "$@" > "$out/$name.txt.tmp"
  mv "$out/$name.txt.tmp" "$out/$name.txt"
  cat "$out/$name.txt"
}

if want evaluator && [ ! -f "$evaluator" ]; then
  resume=()
  [ -f out/evaluator/train/checkpoint.pt ] && resume=(--resume)
  "$umf" evaluator train --data "$corpus" --work out/evaluator/train --out "$evaluator" \
    --steps 3000 --batch 64 --threads "$threads" "${resume[@]}"
fi
if want check && [ ! -f "$out/evaluator_check.txt" ]; then
  "$umf" evaluator check "$evaluator" --data "$corpus" --split test --replications 20 > "$out/evaluator_check.txt.tmp"
  mv "$out/evaluator_check.txt.tmp" "$out/evaluator_check.txt"
  cat "$out/evaluator_check.txt"
fi
if want table1; then
  eval_run table1 "$model" "UMF default" --replications "$reps" --max-singles "$singles" --max-pairs "$pairs" \
    --mm-prompts 20 --mm-samples 10 --no-keep-apart --no-solve
  # What `umf generate` returns: the same model solved onto a skeleton, overlapping people shifted apart.
  eval_run as_generated "$model" "UMF default, as generated" --replications "$reps" --max-singles "$singles" \
    --max-pairs "$pairs" --mm-prompts 0
fi
if want table4; then
  for budget in "0,50" "5,5" "25,25"; do
    eval_run "table4_${budget/,/_}" "$model" "UMF ${budget/,//}/10" --sets pair --pflow-steps "$budget" \
      --replications "$ablation_reps" --max-pairs "$ablation_pairs" --mm-prompts 0
  done
  eval_run table4_45_5 "$model" "UMF 45/5/10" --sets pair --replications "$ablation_reps" \
    --max-pairs "$ablation_pairs" --mm-prompts 0
fi
if want table5; then
  for row in full pflow_k1 shared_transformer noise_free_path no_context_adapter no_recon_loss; do
    if [ ! -f "out/ablations/$row.umf" ]; then echo "== table5 $row: out/ablations/$row.umf missing (samples/train_ablations.sh)"; continue; fi
    eval_run "table5_$row" "out/ablations/$row.umf" "$row" --sets pair,groups --replications "$ablation_reps" \
      --max-pairs "$ablation_pairs" --max-groups "$ablation_groups" --mm-prompts 0
  done
fi
if want plots; then
  /usr/bin/python3 samples/eval_report.py plot-groups "$out/table1.json" "$out/as_generated.json" --out docs/results_groups.png
  ablations=()
  for row in full shared_transformer noise_free_path no_context_adapter no_recon_loss; do
    [ -f "$out/table5_$row.json" ] && ablations+=("$out/table5_$row.json")
  done
  [ ${#ablations[@]} -gt 0 ] && /usr/bin/python3 samples/eval_report.py plot-groups "${ablations[@]}" --out docs/results_groups_ablations.png
  /usr/bin/python3 samples/eval_report.py plot-curves out/default-model/train-vae out/default-model/train-vae-further \
    out/default-model/train-flows out/evaluator/train --out docs/results_training_curves.png
fi
echo "reports in $out; Markdown: /usr/bin/python3 samples/eval_report.py markdown $out/table1.json"

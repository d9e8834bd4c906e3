#!/usr/bin/env bash
# The recipe of the embedded default model: generate the synthetic corpus
# (seed 1, with 1,000 group scenes in the train split for S-Flow), then train
# every stage of the small preset on 2 CPU threads (UMF_TRAIN_THREADS=1 is
# steadier when other work shares the machine), with bf16 matrix products
# (--precision bf16, about 2x faster per step on a CPU with avx512_bf16):
#   1. the VAE, 2,200 steps;
#   2. the same VAE 2,200 steps further (--warm-start: a second cosine cycle,
#      seed 2 for another batch order); it keeps jumps and raised hands that
#      the first 2,200 steps lose (samples/models/MODEL_CARD.md);
#   3. the same VAE 2,400 steps further with the pose term (lambda_pose 1):
#      the arms reach where they should, so a handshake's hands meet; started
#      from stage 2, which has learned the gestures, the term keeps them;
#   4. the same VAE 1,200 steps further with 30% of its windows from the
#      people of the group scenes (--vae-group-share 0.3): pairs alone never
#      put anyone more than about 2 m from the first person, and without this
#      stage the VAE decodes a group's further people, and a newcomer walking
#      up from 3 m away, 0.4-1.0 m from where they are;
#   5. the text encoder, P-Flow and S-Flow on that VAE; 15% of P-Flow's rows
#      are a group scene's first person with the scene's caption, so that
#      P-Flow reads "two people shake hands, then a third walks up and waves"
#      as a handshake; a quarter of S-Flow's
#      3,200 batches come from the group scenes (the first 1-9 people of a
#      scene as context, the next as target), which S-Flow tells from pairs
#      by its group token; from two earlier people on it starts the next
#      person at C plus unit noise (sflow_group_start_noise 1).
# Re-running continues an interrupted run exactly (checkpoint + --resume).
#
#   bash samples/train_default.sh [WORK_DIR]
#
# Writes WORK_DIR/corpus, WORK_DIR/train-vae, WORK_DIR/train-vae-further,
# WORK_DIR/train-vae-pose, WORK_DIR/train-vae-groups, WORK_DIR/train-flows (checkpoint.pt, loss_*.csv each) and
# WORK_DIR/umf-default.umf. To embed it, write its half-precision copy:
#   build/bin/umf model compact --in WORK_DIR/umf-default.umf --out samples/models/umf-default.umf
set -euo pipefail
cd "$(dirname "$0")/.."
work=${1:-out/default-model}
umf=build/bin/umf
[ -x "$umf" ] || bash scripts/build.sh
mkdir -p "$work"
# A corpus of an earlier recipe lacks the train groups or has older captions
# (stats.json's captions_version, kCaptionsVersion in core/include/umf/core/choreography.h);
# its motions are byte for byte what this command writes. The VAE stages read
# only motions, so their checkpoints stay valid; the flows read the captions, so
# a model and checkpoint made on older captions are set aside (*-old-captions)
# and the flows start again.
stats="$work/corpus/stats.json"
old_captions=false
if [ -f "$stats" ] && ! grep -q '"captions_version": 3' "$stats"; then old_captions=true; fi
if [ ! -f "$stats" ] || [ ! -s "$work/corpus/groups/split/train.txt" ] || $old_captions; then
  if $old_captions; then
    for old in "$work/train-flows" "$work/umf-default.umf"; do
      if [ -e "$old" ]; then rm -rf "$old-old-captions"; mv "$old" "$old-old-captions"; fi
    done
  fi
  rm -rf "$work/corpus"
  "$umf" data synth --out "$work/corpus" --seed 1 --singles 20000 --pairs 8000 --groups 200 --train-groups 1000 \
    --threads 2
fi
threads=${UMF_TRAIN_THREADS:-2}

# train STAGE_DIR OUT [ARGS...]: one stage, resumed if its checkpoint exists.
train() {
  local dir=$1 out=$2
  shift 2
  [ -f "$out" ] && return 0
  local resume=()
  [ -f "$dir/checkpoint.pt" ] && resume=(--resume)
  "$umf" train --data "$work/corpus" --work "$dir" --out "$out" --preset small --threads "$threads" \
    --precision bf16 --checkpoint-every 100 "$@" "${resume[@]}"
}

train "$work/train-vae" "$work/vae-first.umf" --stages vae --seed 1 --vae-steps 2200 --vae-batch 32 --vae-lr 2e-4
train "$work/train-vae-further" "$work/vae.umf" --stages vae --seed 2 --vae-steps 2200 --vae-batch 32 --vae-lr 2e-4 \
  --init-from "$work/vae-first.umf" --warm-start
echo '{"lambda_pose": 1}' > "$work/pose-term.json"
train "$work/train-vae-pose" "$work/vae-pose.umf" --stages vae --seed 3 --vae-steps 2400 --vae-batch 32 --vae-lr 2e-4 \
  --init-from "$work/vae.umf" --warm-start --config "$work/pose-term.json"
train "$work/train-vae-groups" "$work/vae-groups.umf" --stages vae --seed 4 --vae-steps 1200 --vae-batch 32 \
  --vae-lr 2e-4 --init-from "$work/vae-pose.umf" --warm-start --config "$work/pose-term.json" --vae-group-share 0.3
echo '{"lambda_pose": 1, "sflow_group_token": true, "sflow_group_start_noise": 1}' > "$work/flows.json"
train "$work/train-flows" "$work/umf-default.umf" --stages pflow,sflow --seed 1 \
  --pflow-steps 3200 --sflow-steps 3200 --flow-batch 64 --flow-lr 2e-4 --sflow-group-share 0.25 \
  --pflow-group-share 0.15 --init-from "$work/vae-groups.umf" --config "$work/flows.json"

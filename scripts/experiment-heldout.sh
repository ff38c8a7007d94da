#!/usr/bin/env bash
# The held-out evaluation of the shipped priors (docs/experiments/heldout.md):
# every test set and split, the canonical pose and the pose sweep, the
# feed-forward priors beside the three baselines; with FINETUNE=1 also the
# fine-tuned default prior on the procedural cars and the meshes at 0°, 30° and 90°.
# Each run writes OUT/<name>/summary.json; fine-tuned fits resume.
# Results: docs/results/heldout-<date>/<name>.json.
set -euo pipefail
SVRF=${SVRF:-target/release/svrf}
OUT=${OUT:-out/heldout}
DATE=${DATE:-$(date -u +%Y%m%d)}
RES=docs/results/heldout-$DATE
mkdir -p "$OUT" "$RES"
# run NAME ARGS...
run() {
  local name=$1
  shift
  "$SVRF" experiment compare "$@" --out "$OUT/$name"
  cp "$OUT/$name/summary.json" "$RES/$name.json"
}
run procedural-validation --set procedural --split validation
run procedural-test --set procedural --split test
run meshes-validation --set meshes --split validation
run meshes-test --set meshes --split test
run meshes-ood --set meshes --split ood
# Held-out kinds: vans, against the prior trained without one (scripts/train-priors.sh).
NOVAN="--prior-finetune models/eval/prior-novan.safetensors --prior-global models/eval/prior-novan.safetensors"
KINDS="--methods prior-global-feedforward,shuffled-input,nearest-train-car,mean-car"
run kinds-validation --set kinds --kind van --split validation $NOVAN $KINDS
run kinds-test --set kinds --kind van --split test $NOVAN $KINDS
run procedural-test-poses --set procedural --split test --poses sweep
run meshes-test-poses --set meshes --split test --poses sweep
if [ "${FINETUNE:-0}" = 1 ]; then
  run procedural-validation-finetune --set procedural --split validation --poses 0,30,90 \
    --methods prior-global-feedforward,prior-finetune,shuffled-input,nearest-train-car,mean-car
  run procedural-test-finetune --set procedural --split test --poses 0,30,90 \
    --methods prior-global-feedforward,prior-finetune,shuffled-input,nearest-train-car,mean-car
  run meshes-validation-finetune --set meshes --split validation --poses 0,30,90 \
    --methods prior-global-feedforward,prior-finetune,shuffled-input,nearest-train-car,mean-car
  run meshes-test-finetune --set meshes --split test --poses 0,30,90 \
    --methods prior-global-feedforward,prior-finetune,shuffled-input,nearest-train-car,mean-car
fi
echo "results: $RES"

#!/usr/bin/env bash
# The adversarial-science experiment, resumable: run it
# again after an interruption and every finished run is only re-evaluated;
# a car whose result file has landed in docs/results/ is not run again.
#   (a) pixel, (a') pixel with (b)'s steps, (b) pixel + adversarial (unposed D,
#   the paper's method), (b+pose) pose-aware D: K=5 held-out cars x 2 seeds;
#   (b) with the old own-car pairing and with eq. (3) read literally: 2 cars x 1 seed.
# The fast preset; (a) 2000 pixel steps, (a') and (b) 200 steps.
# Car by car, so each car's result files land (and can be committed) early:
# OUT/<variant>-s<seed>/<car>/<run>/metrics.json, copied to docs/results/adversarial-science/.
set -euo pipefail
OUT=${OUT:-out/adversarial-science}
SVRF=${SVRF:-target/release/svrf}
THREADS=${THREADS:-2}
# 200 adversarial steps at batch 8 (the paper: batch 16): with exact R1 and
# matching-aware pairs a batch-16 iteration takes 3.5–5.7 s on 2 cores, and
# 24 runs of (b) must fit the ~3 h budget.
STEPS=(--adv-steps 200 --batch 8)
RESULTS=docs/results/adversarial-science
mkdir -p "$OUT" "$RESULTS"
[ -f "$OUT/cars/split.json" ] || "$SVRF" dataset --cars 45 --held-out 5 --views 6 --seed 0 --out "$OUT/cars" --threads "$THREADS"
cars() { tr -d ' \n' < "$OUT/cars/split.json" | sed -n 's/.*"held_out":\[\([^]]*\)\].*/\1/p' | tr -d '"' | tr ',' '\n'; }
collect() {
  for d in "$OUT"/*-s*/; do
    v=$(basename "$d")
    for m in "$d"*/*/metrics.json; do
      [ -f "$m" ] || continue
      car=$(basename "$(dirname "$(dirname "$m")")"); run=$(basename "$(dirname "$m")")
      mkdir -p "$RESULTS/$v/$car"; cp "$m" "$RESULTS/$v/$car/$run.json"
    done
  done
}
run() { # variant seed k [flags...]: the k-th held-out car alone (it keeps seed + k - 1)
  local v=$1 seed=$2 k=$3; shift 3
  local dir="$OUT/$v-s$seed" car
  car=$(cars | sed -n "${k}p")
  # Landed already (docs/results/ holds its file): nothing to run on this machine.
  [ -f "$RESULTS/$v-s$seed/$car/adversarial.json" ] && return 0
  # The pixel runs are the same in every variant: share (a) and (a') with the base run.
  if [ "$v" != b ]; then
    for r in pixel pixel_same_steps; do
      src="$OUT/b-s$seed/$car/$r"
      if [ -f "$src/done" ] && [ ! -d "$dir/$car/$r" ]; then mkdir -p "$dir/$car"; cp -r "$src" "$dir/$car/$r"; fi
    done
  fi
  "$SVRF" experiment paper --dataset "$OUT/cars" --skip-cars $((k - 1)) --cars 1 --seed "$seed" --threads "$THREADS" --out "$dir" "${STEPS[@]}" "$@"
  collect
}
for k in 1 2 3 4 5; do
  for seed in 0 100; do
    run b "$seed" "$k"
    run bpose "$seed" "$k" --pose-aware
  done
done
for k in 1 2; do
  run bowncar 0 "$k" --pairing own-car --joint-d-batch false
  run bliteral 0 "$k" --pairing literal-eq3
done

#!/usr/bin/env bash
# What more data buys a prior at equal compute (the paper's future work 1):
# 317 against 1000 train cars, 6 against 24 views per car, and a
# prior trained without one kind of car, tested on that kind.
# Every prior: global conditioning, 4000 steps, 4 cars x 256 rays a step,
# seed 0 -- the same compute, only the data differs. Resumable: run it again
# and each prior continues from its last checkpoint; evaluations are redone.
#   data:  out/prior-data/cars1010x24  1010 cars (seed 0), 24 random views each,
#          cars 1000-1009 held out (no prior here trains on them)
#          out/prior-data/novan        the first 317 non-van cars, and the last 10 vans held out
# Results: docs/results/prior-data-<date>/ (each prior's summary.json and card, run.json).
set -euo pipefail
SVRF=${SVRF:-target/release/svrf}
OUT=${OUT:-out/prior-data}
STEPS=${STEPS:-4000}
DATE=${DATE:-$(date -u +%Y%m%d)}
RES=docs/results/prior-data-$DATE
BIG=$OUT/cars1010x24
NOVAN=$OUT/novan
mkdir -p "$OUT" "$RES"
[ -f "$BIG/split.json" ] || "$SVRF" dataset --cars 1010 --held-out 10 --views 24 --seed 0 --out "$BIG"
[ -f "$NOVAN/split.json" ] || "$SVRF" dataset --cars 1010 --held-out 10 --hold-out-kind van --train-cars 317 --views 6 --seed 0 --out "$NOVAN"

# train NAME DATA CARS VIEWS
train() {
  "$SVRF" prior train --dataset "$2" --conditioning global --steps "$STEPS" --cars "$3" --views "$4" \
    --seed 0 --out "$OUT/$1.safetensors"
  cp "$OUT/$1.md" "$RES/$1.md"
}
# evaluate NAME DATA TAG: feed-forward on the dataset's 10 held-out cars
evaluate() {
  "$SVRF" experiment compare --dataset "$2" --cars 10 --methods prior-global-feedforward \
    --prior-global "$OUT/$1.safetensors" --out "$OUT/eval-$1-$3"
  cp "$OUT/eval-$1-$3/summary.json" "$RES/$1-on-$3.json"
}
train g317x6 "$BIG" 317 6
evaluate g317x6 "$BIG" cars1010
train g1000x6 "$BIG" 1000 6
evaluate g1000x6 "$BIG" cars1010
train g317x24 "$BIG" 317 24
evaluate g317x24 "$BIG" cars1010
train novan317x6 "$NOVAN" 317 6
evaluate novan317x6 "$NOVAN" vans
evaluate g317x6 "$NOVAN" vans
train g1000x24 "$BIG" 1000 24
evaluate g1000x24 "$BIG" cars1010
printf '{"command": "scripts/experiment-prior-data.sh", "steps": %s, "commit": "%s", "date": "%s", "seed": 0, "machine": "2 cores"}\n' \
  "$STEPS" "${SVRF_COMMIT:-$(git rev-parse --short HEAD)}" "$DATE" > "$RES/run.json"
echo "results: $RES"

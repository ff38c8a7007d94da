#!/usr/bin/env bash
# The 10 held-out cars from their sketches (the sketch prior,
# feed-forward and fine-tuned on the sketch's silhouette) against the same cars
# from photo-style inputs (the pixel prior, feed-forward and fine-tuned).
# Results land in docs/results/compare-{sketch,photo}-TAG/ (summary, report,
# run.json with command, commit and date, and each car's grid). The 12 quick
# drawings our renderer did not make: `cargo run --release -p svrf --features examples --example drawings`.
set -euo pipefail
SVRF=${SVRF:-target/release/svrf}
DATA=${DATA:-out/prior/cars327s}
OUT=${OUT:-out/sketch}
TAG=${TAG:-$(date +%Y%m%d)}
[ -f "$DATA/split.json" ] || "$SVRF" dataset --cars 327 --held-out 10 --views 6 --seed 0 --sketch --sketch-fills --out "$DATA"
declare -A ARGS=(
  [sketch]="--dataset $DATA --cars 10 --input sketch --out $OUT/compare-sketch"
  [photo]="--dataset $DATA --cars 10 --methods prior-pixel-feedforward,prior-finetune --prior-finetune models/prior-pixel.safetensors --out $OUT/compare-photo"
)
for s in sketch photo; do
  [ -f "$OUT/compare-$s/summary.json" ] || "$SVRF" experiment compare ${ARGS[$s]}
  RES="docs/results/compare-$s-$TAG"
  mkdir -p "$RES"
  cp "$OUT/compare-$s/summary.json" "$OUT/compare-$s/report.md" "$RES/"
  for g in "$OUT/compare-$s"/*/grid.png; do car=$(basename "$(dirname "$g")"); mkdir -p "$RES/$car"; cp "$g" "$RES/$car/grid.png"; done
  printf '{"command": "svrf experiment compare %s", "commit": "%s", "date": "%s", "seed": 0, "machine": "2 cores"}\n' \
    "${ARGS[$s]}" "${SVRF_COMMIT:-$(git rev-parse --short HEAD)}" "$TAG" > "$RES/run.json"
done

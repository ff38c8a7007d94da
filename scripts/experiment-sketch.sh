#!/usr/bin/env bash
# Issue 15, item 5: the 10 held-out cars from their sketches (the sketch prior,
# feed-forward and fine-tuned on the sketch's silhouette) against the same cars
# from photo-style inputs (the pixel prior, feed-forward and fine-tuned), and 12
# quick drawings our renderer did not make. Results land in docs/results/.
set -euo pipefail
SVRF=${SVRF:-target/release/svrf}
DATA=${DATA:-out/prior/cars327s}
OUT=${OUT:-out/sketch}
TAG=${TAG:-$(date +%Y%m%d)}
"$SVRF" experiment compare --dataset "$DATA" --cars 10 --input sketch --out "$OUT/compare-sketch"
"$SVRF" experiment compare --dataset "$DATA" --cars 10 --methods prior-pixel-feedforward,prior-finetune \
  --prior-finetune models/prior-pixel.safetensors --out "$OUT/compare-photo"
for s in sketch photo; do
  mkdir -p "docs/results/compare-$s-$TAG"
  cp "$OUT/compare-$s/summary.json" "$OUT/compare-$s/report.md" "docs/results/compare-$s-$TAG/"
done

#!/usr/bin/env bash
# The paper's future work 2: does an input that shows the front
# and one side help? The shipped priors, feed-forward and fine-tuned, on the
# 10 held-out cars of the priors' dataset (cars 317-326, seed 0), from the
# input at 30 and 45 degrees; the 0-degree row is docs/results/compare-20261215.
# The novel angles stay 45, 90, 225, 270 (0 and 180 left out) for every pose.
# Resumable (finished fine-tunes are only re-evaluated).
set -euo pipefail
SVRF=${SVRF:-target/release/svrf}
DATA=${DATA:-out/prior/inputs}
DATE=${DATE:-$(date -u +%Y%m%d)}
RES=docs/results/input-pose-$DATE
METHODS=prior-global-feedforward,prior-pixel-feedforward,prior-finetune
[ -f "$DATA/split.json" ] || "$SVRF" dataset --cars 327 --held-out 10 --train-cars 0 --input-poses 30,45 --seed 0 --out "$DATA"
mkdir -p "$RES"
for pose in 30 45; do
  "$SVRF" experiment compare --dataset "$DATA" --cars 10 --methods "$METHODS" --input-pose "$pose" --out "out/input-pose/deg$pose"
  cp "out/input-pose/deg$pose/summary.json" "$RES/deg$pose.json"
  cp "out/input-pose/deg$pose/report.md" "$RES/deg$pose.md"
done
printf '{"command": "scripts/experiment-input-pose.sh", "commit": "%s", "date": "%s", "seed": 0, "machine": "2 cores"}\n' \
  "${SVRF_COMMIT:-$(git rev-parse --short HEAD)}" "$DATE" > "$RES/run.json"
echo "results: $RES"

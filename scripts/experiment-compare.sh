#!/usr/bin/env bash
# Issue 12's comparison on the 10 held-out cars of the priors' dataset
# (scripts/train-priors.sh), resumable: finished runs are only re-evaluated.
# Copies summary.json, report.md and the grids to docs/results/compare-<date>/
# with run.json (command, commit, date, seed).
set -euo pipefail
SVRF=${SVRF:-target/release/svrf}
DATA=${DATA:-out/prior/cars327}
OUT=${OUT:-out/compare}
METHODS=${METHODS:-pixel,prior-global-feedforward,prior-pixel-feedforward,prior-finetune}
DATE=${DATE:-$(date -u +%Y%m%d)}
CMD="svrf experiment compare --dataset $DATA --cars 10 --methods $METHODS --out $OUT"
"$SVRF" experiment compare --dataset "$DATA" --cars 10 --methods "$METHODS" --out "$OUT"
RES=docs/results/compare-$DATE
mkdir -p "$RES"
cp "$OUT/summary.json" "$OUT/report.md" "$RES/"
for g in "$OUT"/*/grid.png; do car=$(basename "$(dirname "$g")"); mkdir -p "$RES/$car"; cp "$g" "$RES/$car/grid.png"; done
printf '{"command": "%s", "commit": "%s", "date": "%s", "seed": 0, "machine": "2 cores"}\n' \
  "$CMD" "${SVRF_COMMIT:-$(git rev-parse --short HEAD)}" "$DATE" > "$RES/run.json"
echo "results: $RES"

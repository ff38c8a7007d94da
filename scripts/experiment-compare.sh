#!/usr/bin/env bash
# The prior comparison on the 10 held-out cars no shipped prior trained on,
# resumable: finished runs are only re-evaluated. With DATA unset the
# dataset is regenerated from the priors' card, as on a fresh clone, and the
# whole run is timed. Copies summary.json, report.md and the grids to
# docs/results/compare-<date>/ with run.json (command, commit, date, seed,
# wall clock).
set -euo pipefail
SVRF=${SVRF:-target/release/svrf}
DATA=${DATA:-}
OUT=${OUT:-out/compare}
METHODS=${METHODS:-pixel,adversarial,prior-global-feedforward,prior-pixel-feedforward,prior-cs236,prior-finetune,prior-finetune-adversarial}
DATE=${DATE:-$(date -u +%Y%m%d)}
RES=${RES:-docs/results/compare-$DATE}
ARGS=(--cars 10 --methods "$METHODS" --out "$OUT")
[ -n "$DATA" ] && ARGS=(--dataset "$DATA" "${ARGS[@]}")
CMD="svrf experiment compare ${ARGS[*]}"
START=$(date +%s)
"$SVRF" experiment compare "${ARGS[@]}"
WALL=$(( $(date +%s) - START ))
mkdir -p "$RES"
cp "$OUT/summary.json" "$OUT/report.md" "$RES/"
for g in "$OUT"/*/grid.png; do car=$(basename "$(dirname "$g")"); mkdir -p "$RES/$car"; cp "$g" "$RES/$car/grid.png"; done
printf '{"command": "%s", "commit": "%s", "date": "%s", "seed": 0, "machine": "2 cores", "wall_clock_s": %s, "note": "%s"}\n' \
  "$CMD" "${SVRF_COMMIT:-$(git rev-parse --short HEAD)}" "$DATE" "$WALL" "${NOTE:-}" > "$RES/run.json"
echo "results: $RES (wall clock ${WALL} s)"

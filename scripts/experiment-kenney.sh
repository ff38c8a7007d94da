#!/usr/bin/env bash
# Out of distribution: Every method on the four real
# third-party GLB cars (Kenney, CC0; ../shared/data/real), rendered and
# normalised like our cars (front +z), in place of procedural cars.
# Resumable: finished runs are only re-evaluated.
set -euo pipefail
SVRF=${SVRF:-target/release/svrf}
KENNEY=${KENNEY:-../shared/data/real/kenney_racing_vehicles}
OUT=${OUT:-out/compare-kenney}
METHODS=${METHODS:-pixel,prior-global-feedforward,prior-pixel-feedforward,prior-finetune}
DATE=${DATE:-$(date -u +%Y%m%d)}
RES=docs/results/compare-kenney-$DATE
CMD="svrf experiment compare --meshes $KENNEY/*.glb --front +z --methods $METHODS --out $OUT"
"$SVRF" experiment compare --meshes "$KENNEY"/*.glb --front +z --methods "$METHODS" --out "$OUT"
mkdir -p "$RES"
cp "$OUT/summary.json" "$OUT/report.md" "$RES/"
for g in "$OUT"/*/grid.png; do car=$(basename "$(dirname "$g")"); mkdir -p "$RES/$car"; cp "$g" "$RES/$car/grid.png"; done
printf '{"command": "%s", "commit": "%s", "date": "%s", "seed": 0, "machine": "2 cores"}\n' \
  "$CMD" "${SVRF_COMMIT:-$(git rev-parse --short HEAD)}" "$DATE" > "$RES/run.json"
echo "results: $RES"

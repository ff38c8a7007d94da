#!/usr/bin/env bash
# "Any posed dataset fits": a NeRF-synthetic-layout scene
# made by our renderer (21 frames of 400x400 RGBA, cameras on the upper
# hemisphere at radius 4, a car spanning +-1.5; scene::dataset::hemisphere),
# fitted by `svrf fit --views` with the default settings plus --downscale 4
# (100x100) and NeRF-synthetic's white background, frame 20 held out.
# Writes docs/results/views-fit-DATE.json (time and held-out PSNR) and the
# check view beside it. Run it alone on the machine: the time is the claim.
set -euo pipefail
SVRF=${SVRF:-target/release/svrf}
SCENE_BIN=${SCENE_BIN:-target/release/examples/hemisphere_scene}
OUT=${OUT:-out/views-fit}
DATE=${DATE:-$(date -u +%Y%m%d)}
RES=docs/results/views-fit-$DATE
[ -f "$OUT/scene/transforms.json" ] || "$SCENE_BIN" "$OUT/scene" 400 21
CMD="svrf fit --views $OUT/scene --hold-out 20 --downscale 4 --background white --out $OUT/fit"
start=$(date +%s.%N)
"$SVRF" fit --views "$OUT/scene" --hold-out 20 --downscale 4 --background white --out "$OUT/fit" --threads 2
wall=$(echo "$(date +%s.%N) - $start" | bc)
mkdir -p "$RES"
cp "$OUT/fit/check_view.png" "$RES/check_view.png"
python3 - "$OUT/fit/fit.json" "$RES.json" "$CMD" "${SVRF_COMMIT:-$(git rev-parse --short HEAD)}" "$DATE" "$wall" <<'PY'
import json, sys
fit = json.load(open(sys.argv[1]))
out = {"command": sys.argv[3], "commit": sys.argv[4], "date": sys.argv[5], "seed": 0,
       "machine": "2 cores", "wall_clock_s": float(sys.argv[6]), "scene": "scene::dataset::hemisphere default: 21 frames 400x400, radius 4, fov 0.6911, car spanning +-1.5, frame 20 held out",
       "fit": fit}
json.dump(out, open(sys.argv[2], "w"), indent=2)
PY
echo "results: $RES.json"

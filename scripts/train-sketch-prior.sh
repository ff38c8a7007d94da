#!/usr/bin/env bash
# Trains the shipped sketch prior, resumable: run it again after an
# interruption and it continues from its last checkpoint.
#   models/prior-sketch.safetensors  pixel-aligned, inputs: each car's canonical sketch
# Data: the shipped priors' 317 train + 10 held-out cars (seed 0, 6 random views
# each, the same renders), plus a sketch with flat fills of every canonical view.
set -euo pipefail
SVRF=${SVRF:-target/release/svrf}
DATA=${DATA:-out/prior/cars327s}
[ -f "$DATA/split.json" ] || "$SVRF" dataset --cars 327 --held-out 10 --views 6 --seed 0 --sketch --sketch-fills --out "$DATA"
[ -f models/prior-sketch.safetensors ] || "$SVRF" prior train --dataset "$DATA" --input sketch --conditioning pixel --steps 4000 --out models/prior-sketch.safetensors

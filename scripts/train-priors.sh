#!/usr/bin/env bash
# Trains the shipped priors, resumable: run it again after an
# interruption and each prior continues from its last checkpoint.
#   models/prior-pixel.safetensors   pixel-aligned conditioning (pixelNeRF-style)
#   models/prior-global.safetensors  one latent per view (the paper's CS236 baseline)
#   models/eval/prior-novan.safetensors   the global prior's settings on 317 cars without a van,
#                                    for the held-out kinds set (`--set kinds --kind van`)
# Data: 317 train + 10 held-out procedural cars, 6 random views each, seed 0.
set -euo pipefail
SVRF=${SVRF:-target/release/svrf}
DATA=${DATA:-out/prior/cars327}
[ -f "$DATA/split.json" ] || "$SVRF" dataset --cars 327 --held-out 10 --views 6 --seed 0 --out "$DATA"
# The pixel prior was trained at 483c968, before the learning-rate delay and the
# zero-initialised head existed (its metadata records warmup 0, zero_init_head false);
# the global prior at fe5114a, with both (without them its density died in 8 steps).
[ -f models/prior-pixel.safetensors ] || "$SVRF" prior train --dataset "$DATA" --conditioning pixel --steps 4000 --out models/prior-pixel.safetensors
[ -f models/prior-global.safetensors ] || "$SVRF" prior train --dataset "$DATA" --conditioning global --steps 8000 --out models/prior-global.safetensors
NOVAN=${NOVAN:-out/prior/novan380}
[ -f "$NOVAN/split.json" ] || "$SVRF" dataset --cars 380 --held-out 10 --hold-out-kind van --train-cars 317 --views 6 --seed 0 --out "$NOVAN"
[ -f models/eval/prior-novan.safetensors ] || "$SVRF" prior train --dataset "$NOVAN" --conditioning global --steps 8000 --out models/eval/prior-novan.safetensors

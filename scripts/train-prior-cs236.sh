#!/usr/bin/env bash
# Trains models/prior-cs236.safetensors: the paper's CS236
# baseline (Sec. 2.10) -- global conditioning, the canonical-view pixel loss
# plus a conditional adversarial loss on generated views at other poses,
# across cars -- on the shipped priors' data (scripts/train-priors.sh).
# Resumable: run it again after an interruption.
set -euo pipefail
SVRF=${SVRF:-target/release/svrf}
DATA=${DATA:-out/prior/cars327}
STEPS=${STEPS:-3000}
[ -f "$DATA/split.json" ] || "$SVRF" dataset --cars 327 --held-out 10 --views 6 --seed 0 --out "$DATA"
[ -f models/prior-cs236.safetensors ] || "$SVRF" prior train --dataset "$DATA" --conditioning global --loss cs236 \
  --steps "$STEPS" --out models/prior-cs236.safetensors

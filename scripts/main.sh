#!/usr/bin/env bash
# The main job on built-in defaults: dataset → single-view fit → render → eval.
# Outputs go to ${OUT:-out}/ (dataset in cars/, the fit in fit/).
set -euo pipefail
cd "$(dirname "$0")/.."
out=${OUT:-out}
cargo build --release -q -p svrf-cli
svrf=target/release/svrf
$svrf dataset --out "$out/cars"
held=$(sed -n '/"held_out"/,/]/p' "$out/cars/split.json" | grep -o '"car[^"]*"' | head -1 | tr -d '"')
$svrf fit --image "$out/cars/$held/canonical/canonical.png" --symmetry --out "$out/fit"
$svrf render --checkpoint "$out/fit" --out "$out/fit/views.png" --depth --gif "$out/fit/turntable.gif"
$svrf eval --checkpoint "$out/fit" --truth "$out/cars/$held/eval"
echo "results: $out/fit/views.png (Fig. 8 row + depth + opacity), $out/fit/turntable.gif, $out/fit/metrics.md"

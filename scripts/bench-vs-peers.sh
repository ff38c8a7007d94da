#!/usr/bin/env bash
# Runs our four reference workloads and the peers' (JAX jit, torch eager,
# torch.compile where installed) side by side, interleaved per workload and
# thread count, each as its own process under taskset and /usr/bin/time -v,
# in whole passes. Prints a Markdown table with ratios (ours / peer, < 1 is
# faster) from the medians of all passes, and keeps every raw line in
# target/bench/<stamp>.jsonl.
#
#   scripts/bench-vs-peers.sh [PASSES]        (default 2)
#   WORKLOADS="nerf-tiny disc" scripts/bench-vs-peers.sh 3   (a subset)
#
# The peers' virtualenv is ../shared/peers/run_all.sh's ($PEERS_HOME/.venv);
# create it first with `PEERS_REQS=requirements-jax.txt ../shared/peers/run_all.sh --passes 0`
# or the full requirements for torch.
set -euo pipefail
root=$(cd "$(dirname "$0")/.." && pwd)
peers="$root/../shared/peers"
passes=${1:-2}
export PEERS_HOME=${PEERS_HOME:-$HOME/.cache/svrf-peers}
py="$PEERS_HOME/.venv/bin/python"
[ -x "$py" ] || { echo "no peers virtualenv at $PEERS_HOME/.venv (see the comment at the top)" >&2; exit 1; }
frameworks="jax:jit"
"$py" -c 'import torch' 2>/dev/null && frameworks="$frameworks torch:eager torch:compile"
cargo build --release -q -p bench --features examples --example workload
mkdir -p "$root/target/bench"
out="$root/target/bench/$(date +%Y%m%d-%H%M%S).jsonl"
for pass in $(seq 1 "$passes"); do
  for w in ${WORKLOADS:-nerf-coarse nerf-tiny disc sgemm}; do
    for t in 1 2; do
      cpus=$([ "$t" = 1 ] && echo 0 || echo 0,1)
      steps=$([ "$w" = nerf-coarse ] && echo 10 || echo 30)
      echo "pass $pass: svrf $w ${t}t" >&2
      tf=$(mktemp)
      line=$(SVRF_THREADS=$t taskset -c "$cpus" /usr/bin/time -v -o "$tf" "$root/target/release/examples/workload" "$w" "$steps")
      rss=$(awk -F': ' '/Maximum resident/ {print $2}' "$tf"); rm -f "$tf"
      echo "{\"framework\":\"svrf\",\"mode\":\"rust\",\"pass\":$pass,\"peak_rss_kb\":$rss,${line#\{}" >> "$out"
      only=""
      for fm in $frameworks; do
        [ "$w" = sgemm ] && [ "$fm" = torch:compile ] && continue
        only="$only${only:+,}$fm:$w:$t"
      done
      echo "pass $pass: peers $only" >&2
      (cd "$peers" && "$py" driver.py --passes 1 --only "$only" >/dev/null 2>&1) || echo "peer run failed: $only" >&2
      latest=$(ls -t "$PEERS_HOME"/results/*.jsonl 2>/dev/null | head -1)
      # The driver numbers its own single pass 1: set that key to ours
      # (prepending a second "pass" key left JSON readers with the driver's).
      [ -n "$latest" ] && sed -E -e "s/\"pass\": ?[0-9]+/\"pass\": $pass/" \
        -e "/\"pass\": /!s/^\{/{\"pass\": $pass, /" "$latest" >> "$out"
    done
  done
done
python3 "$root/scripts/bench_table.py" "$out"

#!/usr/bin/env bash
# Runs every fuzz target longer than the tests do: CASES (default 100000)
# cases per target; the tests themselves run 2,000.
set -euo pipefail
cd "$(dirname "$0")/.."
SVRF_FUZZ_CASES="${1:-100000}" cargo test --release -p svrf-tests --test fuzz -- --nocapture

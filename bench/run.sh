#!/usr/bin/env bash
# Builds the benchmarks in Release and runs them all; results land in bench/results/
# (one JSON per benchmark and the README.md table). Usage: bench/run.sh [BUILD_DIR]
set -euo pipefail
root=$(cd "$(dirname "$0")/.." && pwd)
build=${1:-$root/build}
cmake -S "$root" -B "$build" -G Ninja -DCMAKE_BUILD_TYPE=Release -DSKINMAP_BUILD_BENCH=ON >/dev/null
cmake --build "$build" -j "$(nproc)" --target bench_all
for bench in "$build"/bench/bench_*; do
  [ -x "$bench" ] || continue
  echo "== $(basename "$bench")"
  "$bench" --results "$root/bench/results"
done
echo "results: $root/bench/results/README.md"

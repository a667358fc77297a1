#!/usr/bin/env bash
# Runs every Google Benchmark program of the build (listed in BUILD/benchmarks.txt) and keeps the JSON.
# Speed goals are ratios against a baseline measured in the same run; see each program's header comment.
set -euo pipefail
build=${1:-build}
out="$build/bench-results"
mkdir -p "$out"
[ -s "$build/benchmarks.txt" ] || { echo "no benchmarks built in $build"; exit 0; }
while read -r prog; do
  [ -x "$prog" ] || continue
  name=$(basename "$prog")
  echo "== $name"
  "$prog" --benchmark_out="$out/$name.json" --benchmark_out_format=json --benchmark_counters_tabular=true
done < "$build/benchmarks.txt"
echo "results: $out/"

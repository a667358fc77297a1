#!/usr/bin/env bash
# Bounded libFuzzer run of every parser fuzz target of a MVHSI_FUZZ build (`make fuzz`; docs/security.md).
# One target at a time, each for SECONDS: the seeds (tests/fuzz/corpus/<parser>) are read, new inputs go to
# BUILD/fuzz/corpus/<parser> (kept between runs, never into the repository), crashes, leaks, timeouts and
# sanitizer reports to BUILD/fuzz/artifacts/<parser>/. Prints executions per target; exits 1 if any target
# found something (copy the artifact into tests/fuzz/corpus/<parser>/ once the parser is fixed).
# Usage: tools/run-fuzzers.sh BUILD [SECONDS] [TARGET…]
set -uo pipefail
build=${1:?usage: tools/run-fuzzers.sh BUILD [SECONDS] [TARGET...]}
seconds=${2:-20}
shift $(( $# >= 2 ? 2 : 1 ))
src=$(cd "$(dirname "$0")/.." && pwd)
targets=("$@")
if [ ${#targets[@]} -eq 0 ]; then
  for d in "$src"/tests/fuzz/corpus/*/; do targets+=("$(basename "$d")"); done
fi
failed=0
printf '%-16s %12s %10s %8s %s\n' target executions exec/s corpus result
for t in "${targets[@]}"; do
  bin="$build/tests/fuzz/${t}_fuzz"
  [ -x "$bin" ] || { echo "$t: $bin not built (cmake --build $build --target mvhsi_fuzzers)" >&2; failed=1; continue; }
  work="$build/fuzz/corpus/$t" art="$build/fuzz/artifacts/$t/" log="$build/fuzz/$t.log"
  mkdir -p "$work" "$art"
  # -timeout: one input taking longer is a finding (a parser must not hang on a small file);
  # -rss_limit_mb/-malloc_limit_mb: so must an allocation driven by a size field.
  "$bin" -max_total_time="$seconds" -timeout=10 -rss_limit_mb=2048 -malloc_limit_mb=1024 -max_len=16384 \
    -print_final_stats=1 -artifact_prefix="$art" "$work" "$src/tests/fuzz/corpus/$t" >"$log" 2>&1
  rc=$?
  runs=$(sed -n 's/^stat::number_of_executed_units: *//p' "$log" | tail -1)
  rate=$(sed -n 's/^stat::average_exec_per_sec: *//p' "$log" | tail -1)
  size=$(find "$work" -type f | wc -l)
  if [ $rc -eq 0 ]; then result=ok; else result="FOUND (rc $rc): $(ls "$art" | head -3 | tr '\n' ' ') see $log"; failed=1; fi
  printf '%-16s %12s %10s %8s %s\n' "$t" "${runs:-?}" "${rate:-?}" "$size" "$result"
done
exit $failed

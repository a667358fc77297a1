#!/usr/bin/env bash
# SPDX-License-Identifier: Apache-2.0
# `make test-tsan`: the daemon's concurrency tests under ThreadSanitizer, in their own tree (BUILD, default
# build-tsan): the controller and its event hub, the preview hub, the device manager and supervisor, the
# processing runner, the sequencer, storage and the protocol runner (test_daemon, test_daemon_protocol).
# The gRPC server tests are not among them: Debian's libgrpc is not instrumented, so TSan cannot see the
# synchronisation inside it and reports races that are not there. -O1: TSan's own guidance, and a build of
# the 200 translation units these tests need that fits the CI budget. Any report fails the run.
# usage: tools/run-tsan.sh [BUILD] [JOBS]
set -euo pipefail
here=$(cd "$(dirname "$0")/.." && pwd)
build=${1:-build-tsan}
jobs=${2:-$(nproc)}
targets=(test_daemon test_daemon_protocol)
cmake -S "$here" -B "$build" -G Ninja -DCMAKE_BUILD_TYPE=RelWithDebInfo \
  -DCMAKE_CXX_FLAGS_RELWITHDEBINFO="-O1 -g1 -DNDEBUG" -DMVHSI_TSAN=ON -DMVHSI_WERROR=ON \
  -DMVHSI_BUILD_BENCHMARKS=OFF ${CMAKE_ARGS:-} >/dev/null
cmake --build "$build" -j "$jobs" --target "${targets[@]}"
build=$(cd "$build" && pwd)  # the tests run in their own directories
# halt_on_error: the first report fails the binary (exit 66) instead of scrolling past. die_after_fork=0:
# the crash tests fork the multi-threaded test process and the child runs the sequencer (it only writes files
# and dies). tools/tsan.supp: reports inside uninstrumented libraries, each with its reason.
export TSAN_OPTIONS="halt_on_error=1 exitcode=66 second_deadlock_stack=1 die_after_fork=0 suppressions=$here/tools/tsan.supp ${TSAN_OPTIONS:-}"
failed=0
for t in "${targets[@]}"; do
  bin=$(find "$build/tests" -type f -name "$t" -perm -u+x | head -n 1)
  start=$(date +%s)
  if (cd "$(dirname "$bin")" && "$bin" --gtest_brief=1 > "$build/$t.tsan.log" 2>&1); then
    echo "tsan: $t clean ($(( $(date +%s) - start )) s)"
  else
    echo "tsan: $t FAILED ($(( $(date +%s) - start )) s); the report:" >&2
    grep -A40 -m1 "WARNING: ThreadSanitizer\|FAILED\|Failure" "$build/$t.tsan.log" >&2 || tail -40 "$build/$t.tsan.log" >&2
    failed=1
  fi
done
exit $failed

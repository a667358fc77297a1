#!/bin/sh
# SPDX-License-Identifier: Apache-2.0
# Stand-in for `mvhsi fuse --serve --progress json` in tests of the processing runner's worker: one job per
# stdin line {"capture":"DIR","out":"DIR"}; what it does with a job is read from DIR/worker_mode:
#   ok (default)  progress lines, OUT/worker.pid (this worker's pid) and results.json, then the done line
#   fail          the done line with ok false, an error and its code
#   crash         dies of SIGSEGV in the middle of the job
#   hang          never answers
set -u
while IFS= read -r line; do
  capture=$(printf '%s' "$line" | sed -n 's/.*"capture":"\([^"]*\)".*/\1/p')
  out=$(printf '%s' "$line" | sed -n 's/.*"out":"\([^"]*\)".*/\1/p')
  mode=ok
  [ -f "$capture/worker_mode" ] && mode=$(cat "$capture/worker_mode")
  echo '{"stage": "oximetry", "fraction": 0.5}'
  case "$mode" in
    ok)
      echo $$ > "$out/worker.pid"
      echo '{"files": [{"path": "worker.pid"}]}' > "$out/results.json"
      echo '{"done": true, "ok": true}' ;;
    fail)
      echo "mvhsi fuse: no white reference" >&2
      echo '{"done": true, "ok": false, "error": "no white reference", "code": "FAILED_PRECONDITION"}' ;;
    crash)
      kill -SEGV $$ ;;
    hang)
      sleep 60 ;;
  esac
done

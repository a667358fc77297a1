#!/usr/bin/env bash
# SPDX-License-Identifier: Apache-2.0
# `make demo-protocol`: the paper's occlusion protocol (1 min baseline, 2 min occlusion, 4 min reperfusion)
# on the simulated rig at a scaled clock (default 30x, $MVHSI_TIME_SCALE), every prompt acknowledged by the
# daemon (--ack-all, simulated rigs only), then its report. Data under ./demo-protocol-data.
# usage: tools/demo_protocol.sh BUILD_DIR
set -euo pipefail
build=$(cd "${1:-build}" && pwd) || { echo "demo: no build directory ${1:-build}" >&2; exit 1; }
here=$(cd "$(dirname "$0")/.." && pwd)
mvhsid=$build/daemon/mvhsid
mvhsictl=$build/clients/mvhsictl/mvhsictl
mvhsi=$build/tools/mvhsi/mvhsi
data=$PWD/demo-protocol-data
config=$here/daemon/config/sim-rig.yaml
scale=${MVHSI_TIME_SCALE:-30}

say() { printf '\033[1mdemo:\033[0m %s\n' "$*"; }
die() { printf 'demo: FAILED: %s\n' "$*" >&2; exit 1; }

for b in "$mvhsid" "$mvhsictl"; do [ -x "$b" ] || die "$b not built (run: make build)"; done
mkdir -p "$data"
log=$data/mvhsid.log
port_file=$data/port
rm -f "$port_file"

# StO2 per capture needs `mvhsi fuse`; without it the run still shows the timing, and says so.
processing=(--no-processing)
if [ -x "$mvhsi" ] && "$mvhsi" --help 2>/dev/null | grep -qw fuse; then
  processing=()
  export PATH="$(dirname "$mvhsi"):$PATH"
else
  say "this build's mvhsi has no 'fuse' subcommand: captures are taken, no StO2 (the report has timing only)"
fi

daemon_pid=
cleanup() {
  if [ -n "$daemon_pid" ] && kill -0 "$daemon_pid" 2>/dev/null; then
    kill -TERM "$daemon_pid" 2>/dev/null || true
    for _ in $(seq 100); do kill -0 "$daemon_pid" 2>/dev/null || break; sleep 0.1; done
    kill -KILL "$daemon_pid" 2>/dev/null || true
  fi
}
trap cleanup EXIT
trap 'die "interrupted"' INT TERM

say "starting mvhsid on the simulated rig at ${scale}x real time, data in $data"
"$mvhsid" --config "$config" --listen 127.0.0.1:0 --data "$data" --port-file "$port_file" \
  --time-scale "$scale" "${processing[@]}" >"$log" 2>&1 &
daemon_pid=$!
for _ in $(seq 300); do
  [ -s "$port_file" ] && break
  kill -0 "$daemon_pid" 2>/dev/null || { tail -n 20 "$log" >&2; die "mvhsid exited during start-up (log: $log)"; }
  sleep 0.1
done
[ -s "$port_file" ] || { tail -n 20 "$log" >&2; die "mvhsid did not start within 30 s (log: $log)"; }
server=127.0.0.1:$(cat "$port_file")
ctl() { "$mvhsictl" --server "$server" "$@"; }
for _ in $(seq 100); do ctl status >/dev/null 2>&1 && break; sleep 0.1; done

say "the occlusion protocol: $(ctl protocol shipped | grep '^occlusion')"
start=$(date +%s)
run=$(ctl protocol run occlusion --subject demo-subject --session demo --ack-all --wait | tail -n 1) \
  || die "the run did not succeed (mvhsictl --server $server protocol show; log: $log)"
say "the run took $(( $(date +%s) - start )) s of wall time"
ctl protocol show "$run"
ctl protocol report "$run" --out "$data/report-$run"
say "report:    $data/report-$run/index.html"
say "kinetics:  $data/report-$run/kinetics.json"
say "documents: $data/runs/$run/documents"

say "stopping mvhsid"
kill -TERM "$daemon_pid"
wait "$daemon_pid" && rc=0 || rc=$?
daemon_pid=
[ "$rc" -eq 0 ] || die "mvhsid exited with status $rc on SIGTERM (log: $log)"
say "done; daemon log: $log"

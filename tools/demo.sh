#!/usr/bin/env bash
# SPDX-License-Identifier: Apache-2.0
# `make demo`: start mvhsid on the simulated rig (loopback, free port, data under ./demo-data), take a
# white/dark reference capture and a subject capture with mvhsictl, wait for processing, show where
# everything is, stop the daemon cleanly. usage: tools/demo.sh BUILD_DIR
set -euo pipefail
build=${1:-build}
here=$(cd "$(dirname "$0")/.." && pwd)
mvhsid=$build/daemon/mvhsid
mvhsictl=$build/clients/mvhsictl/mvhsictl
mvhsi=$build/tools/mvhsi/mvhsi
data=$PWD/demo-data
config=$here/daemon/config/sim-rig.yaml

say() { printf '\033[1mdemo:\033[0m %s\n' "$*"; }
die() { printf 'demo: FAILED: %s\n' "$*" >&2; exit 1; }

for b in "$mvhsid" "$mvhsictl"; do [ -x "$b" ] || die "$b not built (run: make build)"; done
mkdir -p "$data"
log=$data/mvhsid.log
port_file=$data/port
rm -f "$port_file"

# Processing needs `mvhsi fuse`; a build without it still demonstrates acquisition, and says so.
processing=(--no-processing)
if [ -x "$mvhsi" ] && "$mvhsi" --help 2>/dev/null | grep -qw fuse; then
  processing=()
  export PATH="$(dirname "$mvhsi"):$PATH"
else
  say "this build's mvhsi has no 'fuse' subcommand yet: captures are taken, processing is skipped"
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

say "starting mvhsid on the simulated rig ($config), data in $data"
"$mvhsid" --config "$config" --listen 127.0.0.1:0 --data "$data" --port-file "$port_file" "${processing[@]}" \
  >"$log" 2>&1 &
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
ctl status >/dev/null || die "mvhsid on $server does not answer (log: $log)"
ctl status

say "reference capture: white tile, then dark frames (5 bands, LCTF mode)"
ref=$(ctl capture --kind reference --notes "demo white/dark reference") || die "reference capture failed (log: $log)"
say "subject capture: DSLR multiview shot + 5 bands, references from $ref, then processing"
id=$(ctl capture --references "$ref" --subject demo-subject --notes "make demo" --wait) \
  || die "subject capture or its processing failed (see: $mvhsictl --server $server show <id>; log: $log)"
ctl show "$id"

dir=$data/captures/$id
say "raw capture:  $dir (manifest.json lists every file with its SHA-256)"
say "references:   $data/captures/$ref"
if [ -d "$dir/processed" ]; then
  say "results:      $dir/processed"
else
  say "results:      none (processing skipped)"
fi

say "stopping mvhsid"
kill -TERM "$daemon_pid"
wait "$daemon_pid" && rc=0 || rc=$?
daemon_pid=
[ "$rc" -eq 0 ] || die "mvhsid exited with status $rc on SIGTERM (log: $log)"
say "done; daemon log: $log"

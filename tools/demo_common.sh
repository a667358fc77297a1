# SPDX-License-Identifier: Apache-2.0
# What the demo scripts share (sourced, not run): messages, the binaries, whether processing is possible,
# starting mvhsid on loopback with a free port and stopping it on every exit.
# The caller sets build, data and config first.

mvhsid=$build/daemon/mvhsid
mvhsictl=$build/clients/mvhsictl/mvhsictl
mvhsi=$build/tools/mvhsi/mvhsi

say() { printf '\033[1mdemo:\033[0m %s\n' "$*"; }
die() { printf 'demo: FAILED: %s\n' "$*" >&2; exit 1; }

for b in "$mvhsid" "$mvhsictl"; do [ -x "$b" ] || die "$b not built (run: make build)"; done
mkdir -p "$data"
log=$data/mvhsid.log
port_file=$data/port
rm -f "$port_file"

# Processing needs `mvhsi fuse`; without it the demo still shows acquisition. Sets `processing` to the
# daemon's flags; $1 says what is lost without it.
find_processing() {
  processing=(--no-processing)
  if [ -x "$mvhsi" ] && "$mvhsi" --help 2>/dev/null | grep -qw fuse; then
    processing=()
    export PATH="$(dirname "$mvhsi"):$PATH"
  else
    say "this build's mvhsi has no 'fuse' subcommand: $1"
  fi
}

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

# Starts mvhsid with the extra flags given, waits until it answers, and sets `server`.
start_daemon() {
  "$mvhsid" --config "$config" --listen 127.0.0.1:0 --data "$data" --port-file "$port_file" "$@" \
    >"$log" 2>&1 &
  daemon_pid=$!
  for _ in $(seq 300); do
    [ -s "$port_file" ] && break
    kill -0 "$daemon_pid" 2>/dev/null || { tail -n 20 "$log" >&2; die "mvhsid exited during start-up (log: $log)"; }
    sleep 0.1
  done
  [ -s "$port_file" ] || { tail -n 20 "$log" >&2; die "mvhsid did not start within 30 s (log: $log)"; }
  server=127.0.0.1:$(cat "$port_file")
  for _ in $(seq 100); do ctl status >/dev/null 2>&1 && break; sleep 0.1; done
  ctl status >/dev/null || die "mvhsid on $server does not answer (log: $log)"
}
ctl() { "$mvhsictl" --server "$server" "$@"; }

# Stops mvhsid with SIGTERM; a non-zero exit is a failure of the demo.
stop_daemon() {
  say "stopping mvhsid"
  kill -TERM "$daemon_pid"
  wait "$daemon_pid" && rc=0 || rc=$?
  daemon_pid=
  [ "$rc" -eq 0 ] || die "mvhsid exited with status $rc on SIGTERM (log: $log)"
}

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

# The 3-D half of processing needs a rig calibration. A real rig is calibrated once per set-up
# (docs/reconstruction.md); here the simulated rig is photographed like one: 15 mono board shots without the
# tube (15 mm squares) and 15 stereo board shots through it (5 mm squares), then `mvhsi calibrate`.
# calibrate_rig DIR: writes DIR/rig.yml unless it is there (a cache shared by the demos).
calibrate_rig() {
  local calib=$1 rig=$1/rig.yml
  [ -s "$rig" ] && return 0
  # Runs a calibration step with its stderr in LOG; on failure shows the log's tail and stops.
  step() {
    local log=$1 what=$2; shift 2
    "$@" 2>"$log" || { tail -n 20 "$log" >&2; die "$what failed (log: $log)"; }
  }
  mkdir -p "$calib"
  say "calibrating the simulated rig (once; cached in $calib): rendering 15 mono board shots"
  rm -rf "$calib/mono" "$calib/stereo"
  step "$calib/render-mono.log" "rendering the mono boards" \
    "$mvhsi" sim render --scene calib_mono --no-spectral --truth none --quiet --out "$calib/mono" \
    >"$calib/render-mono.json"
  say "mono calibration (9x6 inner corners, 15 mm squares)"
  step "$calib/calibrate-mono.log" "mono calibration" \
    "$mvhsi" calibrate mono --board 9x6 --square 15 --out "$calib/camera.yml" "$calib"/mono/*/dslr/multiview.tiff \
    >"$calib/camera.json"
  say "rendering 15 stereo board shots through the mirror tube"
  step "$calib/render-stereo.log" "rendering the stereo boards" \
    "$mvhsi" sim render --scene calib_stereo --no-spectral --truth none --quiet --out "$calib/stereo" \
    >"$calib/render-stereo.json"
  say "real/virtual stereo calibration of the four mirror views (7x5 inner corners, 5 mm squares)"
  # A failed run must not leave a rig.yml that the next demo would take as the cached calibration.
  "$mvhsi" calibrate stereo --board 7x5 --square 5 --camera "$calib/camera.yml" --out "$rig" \
    "$calib"/stereo/*/dslr/multiview.tiff >"$calib/rig.json" 2>"$calib/calibrate-stereo.log" \
    || { rm -f "$rig"; tail -n 20 "$calib/calibrate-stereo.log" >&2; die "stereo calibration failed"; }
  python3 - "$calib/camera.json" "$calib/rig.json" <<'PY' || true
import json, sys
m, r = json.load(open(sys.argv[1])), json.load(open(sys.argv[2]))
print(f"                mono: {len(m['views'])} images, RMS {m['rms_px']:.3f} px")
for p in r["pairs"]:
    print(f"                pair {p['pair']}: RMS {p['rms_px']:.3f} px, baseline {p['baseline_mm']:.3f} mm")
PY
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

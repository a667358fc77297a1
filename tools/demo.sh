#!/usr/bin/env bash
# SPDX-License-Identifier: Apache-2.0
# `make demo`: start mvhsid on the simulated rig (loopback, free port, data under ./demo-data), take a
# white/dark reference capture and a subject capture with mvhsictl, wait for processing, show where
# everything is, stop the daemon cleanly. usage: tools/demo.sh BUILD_DIR
set -euo pipefail
build=$(cd "${1:-build}" && pwd) || { echo "demo: no build directory ${1:-build}" >&2; exit 1; }
here=$(cd "$(dirname "$0")/.." && pwd)
data=$PWD/demo-data
config=$here/daemon/config/sim-rig.yaml
source "$here/tools/demo_common.sh"
find_processing "captures are taken, processing is skipped"

# The 3-D half needs a rig calibration. A real rig is calibrated once per set-up (docs/reconstruction.md);
# here the simulated rig is photographed like one: 15 mono board shots without the tube (15 mm squares) and
# 15 stereo board shots through it (5 mm squares), then `mvhsi calibrate`. Cached in $data/calibration.
calib=$data/calibration
rig=$calib/rig.yml
# Runs a calibration step with its stderr in LOG; on failure shows the log's tail and stops.
step() {
  local log=$1 what=$2; shift 2
  "$@" 2>"$log" || { tail -n 20 "$log" >&2; die "$what failed (log: $log)"; }
}
if [ ${#processing[@]} -eq 0 ] && [ ! -s "$rig" ]; then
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
fi
# The daemon takes the rig calibration itself (mvhsid --rig; processing.rig in a deployed config).
if [ -s "$rig" ] && [ ${#processing[@]} -eq 0 ]; then
  say "rig calibration: $rig"
  processing=(--rig "$rig")
fi

say "starting mvhsid on the simulated rig ($config), data in $data"
start_daemon "${processing[@]}"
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
  for f in results.json oximetry_sto2.tif oximetry_sto2.png centre_overlay.png surface_oximetry.ply \
           surface_sto2_colour.ply; do
    [ -e "$dir/processed/$f" ] && printf '                %s\n' "$dir/processed/$f"
  done
  if command -v python3 >/dev/null && [ -s "$dir/processed/results.json" ]; then
    python3 - "$dir/processed/results.json" <<'PY' || true
import json, sys
r = json.load(open(sys.argv[1]))
def find(d, *keys):
    for k in keys:
        if isinstance(d, dict) and k in d: d = d[k]
        else: return None
    return d
for label, path in [("CCD StO2 median (valid pixels)", ("oximetry", "median_sto2")),
                    ("3-D points (fused, 4 pairs)", ("reconstruction", "cloud", "valid_points")),
                    ("mean spread across pairs, mm", ("reconstruction", "cloud", "mean_spread_mm")),
                    ("registration inliers", ("registration", "inliers")),
                    ("registration median residual, px", ("registration", "median_px")),
                    ("surface vertices with StO2", ("fusion", "valid_vertices")),
                    ("surface StO2 mean", ("fusion", "mean_sto2"))]:
    v = find(r, *path)
    if isinstance(v, float): v = round(v, 3)
    if v is not None: print(f"                {label}: {v}")
PY
  fi
else
  say "results:      none (processing skipped)"
fi

stop_daemon
say "done; daemon log: $log"

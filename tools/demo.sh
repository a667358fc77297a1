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

# The 3-D half needs a rig calibration (calibrate_rig in demo_common.sh), cached in $data/calibration.
rig=$data/calibration/rig.yml
if [ ${#processing[@]} -eq 0 ]; then calibrate_rig "$data/calibration"; fi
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
  for f in results.json oximetry_sto2.tif oximetry_sto2.png centre_overlay.png surface_oximetry.ply; do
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
    all=$(du -sb "$dir" | cut -f1) processed=$(du -sb "$dir/processed" | cut -f1)
    awk -v all="$all" -v p="$processed" \
      'BEGIN { printf "                bytes: raw %.1f MiB, processed %.1f MiB\n", (all - p) / 2^20, p / 2^20 }'
  fi
else
  say "results:      none (processing skipped)"
fi

stop_daemon
say "done; daemon log: $log"

#!/usr/bin/env bash
# SPDX-License-Identifier: Apache-2.0
# `make demo-protocol`: the paper's occlusion protocol (1 min baseline, 2 min occlusion, 4 min reperfusion,
# a full five-view + cube capture every 10 s) on the simulated rig, every prompt acknowledged by the daemon
# (--ack-all, simulated rigs only), with 3-D processing, then its report with the 3-D snapshots and the
# per-vertex kinetics. Real time by default ($MVHSI_TIME_SCALE speeds the clock up, and the cadence is lost
# once a capture renders for longer than a slot). Data under ./demo-protocol-data.
# - The CCD renders at half its size in each dimension with twice the pixel pitch (the same field of view),
#   so that a capture and its processing fit in a cadence on two cores.
# - The rig calibration is the one `make demo` caches (made here when missing), copied, and the CCD is
#   registered onto the DSLR once, on a textured target (the wound model), as a lab does per set-up: the
#   fingers' skin shows too few features for each capture to be registered on its own.
# usage: tools/demo_protocol.sh BUILD_DIR
set -euo pipefail
build=$(cd "${1:-build}" && pwd) || { echo "demo: no build directory ${1:-build}" >&2; exit 1; }
here=$(cd "$(dirname "$0")/.." && pwd)
data=$PWD/demo-protocol-data
scale=${MVHSI_TIME_SCALE:-1}
source "$here/tools/demo_common.sh"
find_processing "captures are taken, no StO2 (the report has timing only)"
rig=$data/calibration/rig.yml
if [ ${#processing[@]} -eq 0 ]; then
  calibrate_rig "$PWD/demo-data/calibration"
  mkdir -p "$data/calibration"
  cp "$PWD/demo-data/calibration/rig.yml" "$rig"
  rm -f "$data/calibration/rig.registration.json"
  processing=(--rig "$rig")
fi

# daemon/config/sim-rig.yaml with the smaller CCD.
config=$data/sim-rig-protocol.yaml
sed -e 's/^  renderer: .*/&\n  renderer_params: {ccd.width: 672, ccd.height: 512, ccd.pixel_pitch_mm: 0.0129}/' \
    -e '/^  ccd:/,/^  [a-z]/{s/^    width: 1344$/    width: 672/;s/^    height: 1024$/    height: 512/}' \
    "$here/daemon/config/sim-rig.yaml" >"$config"
[ "$(grep -cE '^    (width: 672|height: 512)$|ccd.width: 672' "$config")" -eq 3 ] \
  || die "could not derive $config from daemon/config/sim-rig.yaml (its ccd section changed?)"

say "starting mvhsid on the simulated rig at ${scale}x real time, data in $data"
start_daemon --time-scale "$scale" "${processing[@]}"

if [ ${#processing[@]} -eq 2 ]; then
  say "registering the CCD onto the DSLR once, on the wound model (rig calibration: $rig)"
  ctl load-scene wound_model >/dev/null
  ref=$(ctl capture --kind reference --notes "registration target: references" 2>"$data/registration-capture.log") \
    || die "the registration target's reference capture failed (log: $data/registration-capture.log)"
  target=$(ctl capture --references "$ref" --subject registration-target --no-processing \
    --notes "registration target" 2>>"$data/registration-capture.log") \
    || die "the registration target capture failed (log: $data/registration-capture.log)"
  "$mvhsi" register --capture "$data/captures/$target" --rig "$rig" >"$data/registration.json" \
    2>"$data/registration.log" || { tail -n 5 "$data/registration.log" >&2; die "registration failed"; }
  python3 - "$data/registration.json" <<'PY' || true
import json, sys
r = json.load(open(sys.argv[1]))
print(f"                {r['inliers']} inliers, median residual {r['median_px']:.2f} px -> {r['output']}")
PY
fi

say "the occlusion protocol: $(ctl protocol shipped | grep '^occlusion')"
start=$(date +%s)
run=$(ctl protocol run occlusion --subject demo-subject --session demo --ack-all --wait | tail -n 1) \
  || die "the run did not succeed (mvhsictl --server $server protocol show; log: $log)"
say "the run took $(( $(date +%s) - start )) s of wall time"
ctl protocol show "$run"
ctl protocol report "$run" --out "$data/report-$run"
say "report:    $data/report-$run/index.html"
say "kinetics:  $data/report-$run/kinetics.json"
for f in "$data/report-$run"/snapshot_*.png "$data/report-$run/vertex_kinetics.ply"; do
  [ -e "$f" ] && say "3-D:       $f"
done
say "documents: $data/runs/$run/documents"

stop_daemon
say "done; daemon log: $log"

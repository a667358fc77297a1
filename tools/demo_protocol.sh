#!/usr/bin/env bash
# SPDX-License-Identifier: Apache-2.0
# `make demo-protocol`: the paper's occlusion protocol (1 min baseline, 2 min occlusion, 4 min reperfusion)
# on the simulated rig at a scaled clock (default 30x, $MVHSI_TIME_SCALE), every prompt acknowledged by the
# daemon (--ack-all, simulated rigs only), then its report. Data under ./demo-protocol-data.
# usage: tools/demo_protocol.sh BUILD_DIR
set -euo pipefail
build=$(cd "${1:-build}" && pwd) || { echo "demo: no build directory ${1:-build}" >&2; exit 1; }
here=$(cd "$(dirname "$0")/.." && pwd)
data=$PWD/demo-protocol-data
config=$here/daemon/config/sim-rig.yaml
scale=${MVHSI_TIME_SCALE:-30}
source "$here/tools/demo_common.sh"
find_processing "captures are taken, no StO2 (the report has timing only)"

say "starting mvhsid on the simulated rig at ${scale}x real time, data in $data"
start_daemon --time-scale "$scale" "${processing[@]}"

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

stop_daemon
say "done; daemon log: $log"

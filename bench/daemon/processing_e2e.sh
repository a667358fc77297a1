#!/usr/bin/env bash
# SPDX-License-Identifier: Apache-2.0
# processing_e2e.sh BUILD_DIR RIG.yml [N]: mvhsid on the simulated rig (daemon/config/sim-rig.yaml, loopback,
# a temporary data root, the given rig calibration), one white/dark reference capture, then N (default 3)
# subject captures, each followed to the end of its processing; prints for each the daemon's event times
# capture finished → processing started → processing finished. The first capture after start-up is the one
# a freshly started daemon gives; later ones show the steady state (a warm worker, when the build has one).
set -euo pipefail
build=$(cd "$1" && pwd)
rig=$(cd "$(dirname "$2")" && pwd)/$(basename "$2")
n=${3:-3}
here=$(cd "$(dirname "$0")/../.." && pwd)
data=$(mktemp -d /tmp/processing_e2e.XXXXXX)
export PATH="$build/tools/mvhsi:$PATH"
"$build/daemon/mvhsid" --config "$here/daemon/config/sim-rig.yaml" --listen 127.0.0.1:0 --data "$data" \
  --port-file "$data/port" --rig "$rig" >"$data/mvhsid.log" 2>&1 &
daemon=$!
trap 'kill -TERM $daemon 2>/dev/null; wait $daemon 2>/dev/null; rm -rf "$data"' EXIT
for _ in $(seq 300); do [ -s "$data/port" ] && break; sleep 0.1; done
ctl() { "$build/clients/mvhsictl/mvhsictl" --server "127.0.0.1:$(cat "$data/port")" "$@"; }
for _ in $(seq 100); do ctl status >/dev/null 2>&1 && break; sleep 0.1; done
ref=$(ctl capture --kind reference --notes "processing_e2e reference")
for i in $(seq "$n"); do
  ctl --json capture --references "$ref" --subject e2e --notes "processing_e2e $i" --wait >"$data/events-$i.jsonl"
  python3 - "$data/events-$i.jsonl" "$i" <<'PY'
import json, sys
from datetime import datetime
ev = [json.loads(l) for l in open(sys.argv[1]) if l.startswith("{")]
def t(kind):
    for e in ev:
        if e.get("type") == kind:
            return datetime.strptime(e["time"], "%Y-%m-%dT%H:%M:%S.%fZ")
cf, ps, pf = t("CAPTURE_FINISHED"), t("PROCESSING_STARTED"), t("PROCESSING_FINISHED")
last = [e for e in ev if e.get("type") == "PROCESSING_FINISHED"]
state = last[-1].get("state", "?") if last else "?"
print(f"capture {sys.argv[2]}: capture finished -> processing started {(ps - cf).total_seconds():.2f} s, "
      f"-> processing finished {(pf - cf).total_seconds():.2f} s ({state})")
PY
done

#!/bin/sh
# SPDX-License-Identifier: Apache-2.0
# usage: verify_unit.sh UNIT MVHSID — runs `systemd-analyze verify` on the unit with its binary paths pointed
# at this build (verify checks that ExecStart exists). Exit 77 (skipped) without systemd-analyze.
set -eu
unit=$1 mvhsid=$2
command -v systemd-analyze >/dev/null 2>&1 || { echo "systemd-analyze not installed: skipped"; exit 77; }
tmp=$(mktemp -d)
trap 'rm -rf "$tmp"' EXIT
sed -e "s|/usr/local/bin/mvhsid|$mvhsid|" "$unit" > "$tmp/mvhsid.service"
out=$(SYSTEMD_LOG_LEVEL=notice systemd-analyze verify "$tmp/mvhsid.service" 2>&1) || { echo "$out"; exit 1; }
# verify reports problems on stderr without failing for some classes: treat any line about our unit as an error.
if echo "$out" | grep -q "mvhsid.service"; then echo "$out"; exit 1; fi
echo "systemd-analyze verify: ok"

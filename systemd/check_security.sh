#!/bin/sh
# SPDX-License-Identifier: Apache-2.0
# usage: check_security.sh UNIT MAX — `systemd-analyze security --offline=yes` on the unit file; fails when its
# overall exposure exceeds MAX. Exit 77 (skipped) without systemd-analyze or without offline analysis (< v250).
set -eu
unit=$1 max=$2
command -v systemd-analyze >/dev/null 2>&1 || { echo "systemd-analyze not installed: skipped"; exit 77; }
tmp=$(mktemp -d)
trap 'rm -rf "$tmp"' EXIT
cp "$unit" "$tmp/"
out=$(SYSTEMD_LOG_LEVEL=err systemd-analyze security --offline=yes --no-pager "$tmp/$(basename "$unit")" 2>&1) || {
  if echo "$out" | grep -q "unrecognized option"; then echo "systemd-analyze has no --offline: skipped"; exit 77; fi
}
level=$(echo "$out" | sed -n 's/.*Overall exposure level for [^:]*: \([0-9.]*\).*/\1/p')
[ -n "$level" ] || { echo "$out"; echo "no exposure level in the output"; exit 1; }
echo "$out" | grep '✗' || true
echo "overall exposure $level (limit $max)"
awk -v l="$level" -v m="$max" 'BEGIN { exit !(l <= m) }' || { echo "exposure $level exceeds $max"; exit 1; }

#!/bin/sh
# SPDX-License-Identifier: Apache-2.0
# A small `mvhsi sim render` (the simulator writes capture directories too) validated against docs/schema.
# usage: validate_sim_render.sh MVHSI VALIDATOR SCHEMA_DIR
set -eu
out=$(mktemp -d)
trap 'rm -rf "$out"' EXIT
"$1" sim render --scene blood_phantom -p recipe=2 -p dslr.width=536 -p dslr.height=356 -p ccd.width=168 \
  -p ccd.height=128 --wavelengths 560,576 --quiet --out "$out/render" >/dev/null
/usr/bin/python3 "$2" "$3" "$out/render"

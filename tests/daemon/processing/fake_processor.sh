#!/bin/sh
# SPDX-License-Identifier: Apache-2.0
# Stand-in for `mvhsi fuse CAPTURE_DIR --out OUT_DIR --progress json` in tests of the processing runner.
# usage: fake_processor.sh MODE CAPTURE_DIR OUT_DIR
#   ok      JSON-lines progress on stdout, a result file + results.json in OUT_DIR, exit 0
#   surface as ok, and for a capture with a DSLR shot also a fused surface (processed/surface_oximetry.ply: a
#           3 × 3 vertex patch with u_px, v_px and sto2) with results.json's fusion and tissue summaries
#   fail    a message on stderr, exit 3
#   fail-coded  as `mvhsi fuse --progress json` fails: the done line with the error and its code, exit 1
#   crash   dies of SIGSEGV
#   hang    leaves a grandchild behind (its pid in OUT_DIR/child.pid) and never exits
#   tamper  tries to modify a raw frame of the capture, then exits 0
#   hang-once  as hang the first time a capture is processed, as ok after that (the marker is a file
#              beside the data root's captures/ folder: nothing in the capture directory changes)
set -u
mode=$1 capture=$2 out=$3
if [ "$mode" = hang-once ]; then
  marker="$capture/../../hung-once-$(basename "$capture")"
  if [ -e "$marker" ]; then mode=ok; else : > "$marker"; mode=hang; fi
fi
case "$mode" in
  surface)
    ls "$capture/spectral" > "$out/bands.txt"
    if [ ! -e "$capture/dslr/multiview.tiff" ]; then
      echo '{"files": [{"path": "bands.txt"}], "oximetry": {"tissue": {"mean_sto2": 0.6}}}' > "$out/results.json"
      exit 0
    fi
    {
      printf 'ply\nformat ascii 1.0\nelement vertex 9\nproperty float x\nproperty float y\nproperty float z\n'
      printf 'property ushort u_px\nproperty ushort v_px\nproperty float sto2\n'
      printf 'element face 8\nproperty list uchar int vertex_indices\nend_header\n'
      for j in 0 1 2; do for i in 0 1 2; do
        echo "$i $j $((50 + (i - 1) * (i - 1) + (j - 1) * (j - 1))) $((100 + 4 * i)) $((200 + 4 * j)) 0.$((6 + i))"
      done; done
      for j in 0 1; do for i in 0 1; do
        a=$((3 * j + i))
        echo "3 $a $((a + 3)) $((a + 1))"
        echo "3 $((a + 1)) $((a + 3)) $((a + 4))"
      done; done
    } > "$out/surface_oximetry.ply"
    echo '{"files": [{"path": "bands.txt"}, {"path": "surface_oximetry.ply"}], "fused": true,
           "fusion": {"vertices": 9, "valid_vertices": 9, "mean_sto2": 0.7},
           "oximetry": {"tissue": {"mean_sto2": 0.6}}}' > "$out/results.json"
    exit 0 ;;
  ok)
    echo '{"stage": "reconstruct", "fraction": 0.25, "message": "matching views"}'
    echo "plain log line on stdout"
    echo '{"stage": "oximetry", "fraction": 0.75}'
    ls "$capture/spectral" > "$out/bands.txt"
    echo '{"files": [{"path": "bands.txt"}]}' > "$out/results.json"
    echo '{"stage": "done", "fraction": 1.0}'
    exit 0 ;;
  fail)
    echo '{"stage": "reconstruct", "fraction": 0.1}'
    echo "fuse: calibration file missing" >&2
    exit 3 ;;
  fail-coded)
    echo '{"stage": "reconstruct", "fraction": 0.1}'
    echo 'mvhsi fuse: no rig calibration at /nowhere/rig.yml' >&2
    echo '{"done": true, "ok": false, "error": "no rig calibration at /nowhere/rig.yml", "code": "NOT_FOUND"}'
    exit 1 ;;
  crash)
    kill -SEGV $$ ;;
  hang)
    sleep 60 &
    echo $! > "$out/child.pid"
    echo '{"stage": "waiting", "fraction": 0.5}'
    sleep 60 ;;
  tamper)
    f=$(ls "$capture"/spectral/*.tiff | head -n 1)
    chmod u+w "$f" && printf 'X' | dd of="$f" bs=1 seek=100 conv=notrunc 2>/dev/null
    exit 0 ;;
esac
echo "unknown mode $mode" >&2
exit 2

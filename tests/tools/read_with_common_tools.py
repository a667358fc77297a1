#!/usr/bin/python3
# SPDX-License-Identifier: Apache-2.0
"""Reads the TIFFs and PLYs a test listed with libraries other than the project's writers (tifffile, meshio:
Debian's python3-tifffile and python3-meshio) and compares them with the values the test dumped as raw
little-endian arrays. Usage: read_with_common_tools.py MANIFEST.json. Exit 0 when every file reads back
identically, 1 (naming the file and what differs) otherwise."""
import json
import sys

import meshio
import numpy as np
import tifffile


def expected(entry, key="bin"):
    return np.fromfile(entry[key], dtype=entry["dtype"]).reshape(entry["shape"])


def same_bits(a, b):
    a, b = np.ascontiguousarray(a), np.ascontiguousarray(b)
    return a.shape == b.shape and a.dtype == b.dtype and a.tobytes() == b.tobytes()


def check_tiff(entry):
    with tifffile.TiffFile(entry["tiff"]) as t:
        page = t.pages[0]
        if entry.get("compressed") and page.compression == tifffile.COMPRESSION.NONE:
            return "is not compressed"
        data = page.asarray()
    want = expected(entry)
    if data.ndim == 2 and want.ndim == 3 and want.shape[2] == 1:
        want = want[:, :, 0]
    if data.shape != want.shape or data.dtype != want.dtype:
        return f"tifffile reads {data.dtype}{list(data.shape)}, not the {want.dtype}{list(want.shape)} written"
    if not same_bits(data, want):
        return "tifffile decodes other sample values"
    return None


def check_ply(entry):
    mesh = meshio.read(entry["ply"])
    if not same_bits(mesh.points.astype(np.float32), expected(entry["points"])):
        return "vertex positions differ"
    triangles = [c.data for c in mesh.cells if c.type == "triangle"]
    want_faces = expected(entry["faces"])
    if len(want_faces) and (not triangles or not np.array_equal(triangles[0], want_faces)):
        return "faces differ"
    for name, prop in entry["properties"].items():
        if name not in mesh.point_data:
            return f"meshio finds no vertex property '{name}'"
        got = mesh.point_data[name]
        want = expected(prop)
        if got.dtype.itemsize != want.dtype.itemsize or not same_bits(got.view(want.dtype), want):
            return f"vertex property '{name}' differs ({got.dtype} read, {want.dtype} written)"
    return None


def main():
    manifest = json.load(open(sys.argv[1]))
    failures = []
    for entry in manifest["tiffs"]:
        why = check_tiff(entry)
        if why:
            failures.append(f"{entry['tiff']}: {why}")
    for entry in manifest["plys"]:
        why = check_ply(entry)
        if why:
            failures.append(f"{entry['ply']}: {why}")
    for f in failures:
        print(f)
    print(f"{len(manifest['tiffs']) + len(manifest['plys']) - len(failures)} files read identically, "
          f"{len(failures)} differ")
    return 1 if failures else 0


if __name__ == "__main__":
    sys.exit(main())

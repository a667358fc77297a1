#!/usr/bin/python3
# SPDX-License-Identifier: Apache-2.0
"""Bytes per file of one capture directory, or of two side by side (before/after), as a Markdown table with
the raw capture's and the processed output's totals.
Usage: tools/capture_bytes.py CAPTURE_DIR [OTHER_CAPTURE_DIR]"""
import os
import sys


def sizes(root):
    out = {}
    for base, _, files in os.walk(root):
        for f in files:
            path = os.path.join(base, f)
            out[os.path.relpath(path, root)] = os.path.getsize(path)
    return out


def mib(n):
    return "" if n is None else f"{n / 2**20:.2f}"


def main():
    dirs = sys.argv[1:3]
    if not dirs:
        print(__doc__, file=sys.stderr)
        return 2
    tables = [sizes(d) for d in dirs]
    names = sorted(set().union(*tables), key=lambda p: (p.startswith("processed"), p))
    print("| file | " + " | ".join(f"MiB ({os.path.basename(os.path.normpath(d))})" for d in dirs) + " |")
    print("|---|" + "---:|" * len(dirs))
    for name in names:
        print(f"| {name} | " + " | ".join(mib(t.get(name)) for t in tables) + " |")
    for label, pick in (("raw capture", lambda p: not p.startswith("processed")),
                        ("processed", lambda p: p.startswith("processed"))):
        totals = [sum(v for k, v in t.items() if pick(k)) for t in tables]
        print(f"| **{label}** | " + " | ".join(f"**{mib(v)}**" for v in totals) + " |")
    return 0


if __name__ == "__main__":
    sys.exit(main())

#!/usr/bin/python3
# SPDX-License-Identifier: Apache-2.0
"""Validates capture files against the project's JSON Schemas (docs/schema/).

usage: validate_capture_files.py SCHEMA_DIR [--expect-invalid] PATH...

Each PATH is a manifest.json / results.json / files.json, or a directory searched for them (recursively). The schema is
chosen by the file's own "schema" field: mvhsi.capture/1 is SCHEMA_DIR/mvhsi.capture-1.schema.json. Exit status 0 when
every file is valid (with --expect-invalid: when every file is invalid) and at least one file was checked.
"""
import json
import pathlib
import sys

import jsonschema

NAMES = ("manifest.json", "results.json", "files.json")


def files_of(path):
    p = pathlib.Path(path)
    if p.is_dir():
        return sorted(f for name in NAMES for f in p.rglob(name))
    return [p]


def main(argv):
    if len(argv) < 3:
        print(__doc__, file=sys.stderr)
        return 2
    schema_dir = pathlib.Path(argv[1])
    expect_invalid = argv[2] == "--expect-invalid"
    paths = argv[3:] if expect_invalid else argv[2:]
    validators = {}
    for f in sorted(schema_dir.glob("*.schema.json")):
        schema = json.loads(f.read_text())
        jsonschema.Draft202012Validator.check_schema(schema)
        name = f.name[: -len(".schema.json")]
        version = name.rsplit("-", 1)
        validators[version[0] + "/" + version[1]] = jsonschema.Draft202012Validator(schema)
    checked, failed = 0, 0
    for path in paths:
        for f in files_of(path):
            doc = json.loads(f.read_text())
            name = doc.get("schema") if isinstance(doc, dict) else None
            if name not in validators:
                # Other JSON of the same name (the reconstruction's results.json has its own schema).
                if f.name != "results.json" or name == "mvhsi.results/1":
                    print(f"{f}: no schema for '{name}'")
                    failed += 1
                continue
            errors = sorted(validators[name].iter_errors(doc), key=lambda e: list(e.absolute_path))
            checked += 1
            for e in errors:
                where = "/".join(str(p) for p in e.absolute_path) or "(top)"
                print(f"{f}: {where}: {e.message}")
            failed += bool(errors)
            if not errors:
                print(f"{f}: valid {name}")
    if checked == 0:
        print("no capture files found in " + " ".join(paths), file=sys.stderr)
        return 1
    if expect_invalid:
        return 0 if failed == checked else 1
    return 0 if failed == 0 else 1


if __name__ == "__main__":
    sys.exit(main(sys.argv))

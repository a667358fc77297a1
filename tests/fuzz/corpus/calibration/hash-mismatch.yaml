%YAML:1.0
---
schema: "mvhsi.calibration/1"
kind: camera
content_sha256: "0000"

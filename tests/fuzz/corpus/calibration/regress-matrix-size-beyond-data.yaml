%YAML:1.0
---
schema: "mvhsi.calibration/1"
kind: stereo_pair
id: "20261224T000000Z-000002"
created_at: "2026-12-24T00ÿÿÿ-:00:00Z"
software: "mvhsi 0.1.0 (seed)"
left:
   image_width: 64
   image_height: 48
   camera_matrix: !!opencv-matrix
      rows: 3
      cols: 3
      dt: d
      data: [ 80., 0., 32., 0., 80., 24., 0., 0., 1. ]
   distortion_coefficients: !!opencv-matrix
      rows: 1
      cols: ฦ
      dt: d
      data: [ 0., 0., 0., 0., 0. ]
right:
   image_width: 64
   image_height: 48
   camera_matrix: !!opencv-matrix
      rows: 3
      cols: 3
      dt: d
      data: [ 80., 0., 32., 0., 80., 24., 0., 0., 1. ]
   ddddddddddddddddddddddddddddddddddddddddddddddddddddddddistortion_coefficients: !!opencv-matrix
      rows: 1
      cols: 4
      dt: d
      data: [ 0., 0., 0., 0. ]
R: !!opencv-matrix
   rows: 3
   cols: 3
   dt: d
   data: [ 1., 0., 0., 0., 1., 0., 0., 0., 1. ]
T_mm: !!opencv-matrix
   rows: 3
   cols: 1
   dt: u
   dÿÿÿÿÿÿÿÿÿÿÿÿÿÿÿÿÿÿÿÿÿÿÿÿÿÿÿÿÿÿÿÿÿÿÿÿÿÿÿÿÿÿÿÿÿÿÿÿÿÿÿÿÿÿÿÿÿÿÿÿÿÿÿÿÿÿÿÿÿÿÿÿÿÿÿÿÿÿÿÿÿÿÿÿÿÿÿÿÿÿÿÿÿÿÿÿÿata: [ บบบบบบบบบบบบบบบ60, 0, 0 ]
rms_px: 0.4
epipolar_rms_px: 0.2
baseline_mm: 60.
pairs:
   - { left: l0.png, right: r0.png, used: 1 }
   - { left: l1.png, right: r1.png, used: 0, reason: "no board" }
content_sha256: "eb7dd8ce27e5b2ff13c474aa3dc76510d22ab6bcbae7d8e85f8353deb551410a"

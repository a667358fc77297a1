%YAML:1.0
---
schema: "mvhsi.calibration/1"
kind: rig
id: "20261224T000000Z-000001"
created_at: "2026-12-24T00:00:00Z"
software: "mvhsi 0.1.0 (seed)"
image_width: 64
image_height: 48
camera_matrix: !!opencv-matrix
   rows: 3
   cols: 3
   dt: d
   data: [ 80., 0., 32., 0., 80., 24., 0., 0., 1. ]
distortion_coefficients: !!opencv-matrix
   rows: 1
   cols: 5
   dt: d
   data: [ 0., 0., 0., 0., 0. ]
rms_px: 0.3
tube:
   axis: [ 0., 0., 1. ]
   near_mm: 10.
   far_mm: 120.
   far_source: measured
working_volume:
   z_min_mm: 100.
   z_max_mm: 140.
views:
   - { name: centre, roi: [ 20, 14, 24, 20 ], flip: none }
   - { name: left, roi: [ 0, 14, 20, 20 ], flip: horizontal, mirror: { normal: [ 0.9950371902, 0., 0.0995037190 ], distance_mm: 12. },
       calibration: { shots_used: 3, partial_shots: 0, corners: 54, rms_px: 0.4, epipolar_rms_px: 0.2, note: "", shots: [ 0, 1, 2 ] } }
   - { name: right, roi: [ 44, 14, 20, 20 ], flip: horizontal, mirror: { normal: [ -0.9950371902, 0., 0.0995037190 ], distance_mm: 12. } }
   - { name: top, roi: [ 20, 0, 24, 14 ], flip: vertical, mirror: { normal: [ 0., 0.9950371902, 0.0995037190 ], distance_mm: 12. } }
   - { name: bottom, roi: [ 20, 34, 24, 14 ], flip: vertical, mirror: { normal: [ 0., -0.9950371902, 0.0995037190 ], distance_mm: 12. },
       calibration: { free_stereo: { rms_px: 0.5, baseline_mm: 24., reflection_residual_mrad: 1. } } }
content_sha256: "0b43c5f37b28cc56cabfed80d7734b80797336463fc5854cfa516c53d6398cba"

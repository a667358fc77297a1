%YAML:1.0
---
ccd_to_centre_homography: !!opencv-matrix
   rows: 3
   cols: 3
   dt: d
   data: [ 2.04, 0.02, 25., -0.02, 2.02, -8.5, 2e-06, -4e-06, 2. ]

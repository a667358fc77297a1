name: calib_stereo
description: >-
  Stereo calibration of the real/virtual sub-camera pairs (paper 2.2.3): 15 images of a small flat
  checkerboard with 5 mm squares at random poses inside the 40x40x10 mm working volume around the target
  plane. Every pose is fully visible in the centre, left and right views and in the top or the bottom view
  (the top/bottom views are cut by the sensor height, so no pose can be in both).
builder: board_poses
spectral: false
params:
  square_mm: {type: number, default: 5, min: 0.5, max: 50, doc: "checker square side, mm"}
  cols: {type: integer, default: 7, min: 2, max: 40, doc: "inner corners along x"}
  rows: {type: integer, default: 5, min: 2, max: 40, doc: "inner corners along y"}
  margin_mm: {type: number, default: 2, min: 0, max: 50, doc: "white margin around the squares, mm"}
  count: {type: integer, default: 15, min: 1, max: 200, doc: "number of poses"}
  z_min_mm: {type: number, default: -5, min: -9, max: 100, doc: "nearest board centre, relative to the target plane, mm"}
  z_max_mm: {type: number, default: 5, min: -9, max: 100, doc: "farthest board centre, relative to the target plane, mm"}
  max_tilt_deg: {type: number, default: 25, min: 0, max: 60, doc: "largest tilt of the board normal from the axis"}
  max_roll_deg: {type: number, default: 15, min: 0, max: 180, doc: "largest in-plane rotation"}
  xy_range_mm: {type: number, default: 40, min: 0, max: 200, doc: "lateral range of board centres (each axis, +-half), mm"}
  visibility: {type: text, default: stereo, choices: [image, stereo], doc: "image: whole board in the centre view; stereo: centre, left, right and top or bottom"}
  background_z_mm: {type: number, default: 40, min: 5, max: 1000, doc: "black cloth behind the boards, relative to the target plane, mm"}

name: calib_mono
description: >-
  Camera calibration (paper 2.2.2): 15 images of a flat 15 mm checkerboard at random positions and
  orientations. The mirror tube is removed (tube.present=false) so the board can fill the frame and
  constrain the distortion out to the corners; the camera stays where it is, so the intrinsics are those
  of the multiview shots. Set tube.present=true for poses inside the working volume instead.
builder: board_poses
spectral: false
params:
  square_mm: {type: number, default: 15, min: 0.5, max: 100, doc: "checker square side, mm"}
  cols: {type: integer, default: 9, min: 2, max: 40, doc: "inner corners along x"}
  rows: {type: integer, default: 6, min: 2, max: 40, doc: "inner corners along y"}
  margin_mm: {type: number, default: 8, min: 0, max: 100, doc: "white margin around the squares, mm"}
  count: {type: integer, default: 15, min: 1, max: 200, doc: "number of poses"}
  z_min_mm: {type: number, default: 230, min: 10, max: 5000, doc: "nearest board centre distance, mm"}
  z_max_mm: {type: number, default: 420, min: 10, max: 5000, doc: "farthest board centre distance, mm"}
  max_tilt_deg: {type: number, default: 35, min: 0, max: 70, doc: "largest tilt of the board normal from the axis"}
  max_roll_deg: {type: number, default: 20, min: 0, max: 180, doc: "largest in-plane rotation"}
  xy_range_mm: {type: number, default: 200, min: 0, max: 5000, doc: "lateral range of board centres (each axis, +-half), mm"}
  visibility: {type: text, default: image, choices: [image, stereo], doc: "image: whole board in the image; stereo: in centre, left, right and top or bottom views"}
  background_z_mm: {type: number, default: 700, min: 10, max: 10000, doc: "wall behind the boards, mm"}
rig_defaults:
  tube.present: false
  rig.reference_distance_mm: 320

name: axial_series
description: >-
  Axial resolution (paper 2.4.1, Fig. 10): the flat checkerboard on a translation stage moved along the
  system axis, 15 positions over 7 mm in 0.5 mm steps, centred on the target plane. One shot per position;
  truth: the plane of each position and its offset.
builder: board_axial
spectral: false
params:
  step_mm: {type: number, default: 0.5, min: 0.001, max: 10, doc: "stage step, mm"}
  count: {type: integer, default: 15, min: 1, max: 200, doc: "number of positions"}
  start_mm: {type: number, default: -3.5, min: -9, max: 100, doc: "first position relative to the target plane, mm"}
  square_mm: {type: number, default: 4, min: 0.5, max: 50, doc: "checker square side, mm"}
  cols: {type: integer, default: 8, min: 2, max: 40, doc: "inner corners along x"}
  rows: {type: integer, default: 8, min: 2, max: 40, doc: "inner corners along y"}
  margin_mm: {type: number, default: 2, min: 0, max: 50, doc: "white margin, mm"}
  tilt_x_deg: {type: number, default: 4, min: -60, max: 60, doc: "board rotation about x"}
  tilt_y_deg: {type: number, default: -3, min: -60, max: 60, doc: "board rotation about y"}
  background_z_mm: {type: number, default: 40, min: 5, max: 1000, doc: "black cloth behind, relative to the target plane, mm"}

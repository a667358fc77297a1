name: checkerboard_flat
description: >-
  Reconstruction accuracy (paper 2.4.1): a flat checkerboard with 8x8 = 64 inner corners at the target
  plane, slightly tilted. Truth: the board plane and the 64 corners in 3-D and in every view.
builder: board_flat
spectral: false
params:
  square_mm: {type: number, default: 4, min: 0.5, max: 50, doc: "checker square side, mm"}
  cols: {type: integer, default: 8, min: 2, max: 40, doc: "inner corners along x"}
  rows: {type: integer, default: 8, min: 2, max: 40, doc: "inner corners along y"}
  margin_mm: {type: number, default: 2, min: 0, max: 50, doc: "white margin, mm"}
  offset_z_mm: {type: number, default: 0, min: -9, max: 100, doc: "board centre relative to the target plane, mm"}
  offset_x_mm: {type: number, default: 0, min: -50, max: 50, doc: "board centre x, mm"}
  offset_y_mm: {type: number, default: 0, min: -50, max: 50, doc: "board centre y, mm"}
  tilt_x_deg: {type: number, default: 8, min: -60, max: 60, doc: "rotation about x"}
  tilt_y_deg: {type: number, default: -5, min: -60, max: 60, doc: "rotation about y"}
  roll_deg: {type: number, default: 3, min: -180, max: 180, doc: "in-plane rotation"}
  background_z_mm: {type: number, default: 40, min: 5, max: 1000, doc: "black cloth behind the board, relative to the target plane, mm"}

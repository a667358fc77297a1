name: checkerboard_cylinder
description: >-
  Reconstruction accuracy (paper 2.4.1): a checkerboard wrapped on a cylinder of diameter 57.70 mm, 8x8
  inner corners (squares measured along the arc), axis perpendicular to the optical axis, apex at the
  target plane. Truth: axis point and direction, diameter, corners in 3-D and in every view.
builder: board_cylinder
spectral: false
params:
  diameter_mm: {type: number, default: 57.70, min: 5, max: 500, doc: "cylinder diameter, mm"}
  length_mm: {type: number, default: 60, min: 5, max: 500, doc: "cylinder length, mm"}
  square_mm: {type: number, default: 4, min: 0.5, max: 50, doc: "checker square side (arc length), mm"}
  cols: {type: integer, default: 8, min: 2, max: 40, doc: "inner corners around the circumference"}
  rows: {type: integer, default: 8, min: 2, max: 40, doc: "inner corners along the axis"}
  axis_angle_deg: {type: number, default: 90, min: -180, max: 180, doc: "axis direction in the x-y plane (90 = along y)"}
  axis_tilt_deg: {type: number, default: 3, min: -45, max: 45, doc: "axis tilt out of the x-y plane"}
  offset_z_mm: {type: number, default: 0, min: -9, max: 100, doc: "apex relative to the target plane, mm"}
  background_z_mm: {type: number, default: 70, min: 5, max: 1000, doc: "black cloth behind, relative to the target plane, mm"}

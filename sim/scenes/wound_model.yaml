name: wound_model
description: >-
  Pressure-ulcer foot model (paper 2.4.2): a smooth heel-like dome (ellipsoid cap) with an elliptical
  crater wound, on a gypsum base. Skin and wound bed are tissue materials (diffusion-theory reflectance,
  skin texture blurred by sub-surface scattering, specular highlights). Truth: wound area (projected and on
  the surface), maximum depth, volume below the intact dome, rim outline, per-pixel 3-D and StO2.
builder: wound
spectral: true
params:
  dome_ax_mm: {type: number, default: 60, min: 10, max: 500, doc: "dome semi-axis x, mm"}
  dome_ay_mm: {type: number, default: 40, min: 10, max: 500, doc: "dome semi-axis y, mm"}
  dome_az_mm: {type: number, default: 30, min: 2, max: 500, doc: "dome semi-axis z (height scale), mm"}
  dome_rho_max: {type: number, default: 0.85, min: 0.1, max: 0.99, doc: "dome cut-off (fraction of the semi-axes)"}
  tilt_x_deg: {type: number, default: 12, min: -45, max: 45, doc: "dome rotation about x"}
  tilt_y_deg: {type: number, default: -6, min: -45, max: 45, doc: "dome rotation about y"}
  apex_offset_z_mm: {type: number, default: -3, min: -9, max: 50, doc: "dome apex relative to the target plane, mm"}
  wound_a_mm: {type: number, default: 9, min: 0.5, max: 40, doc: "crater semi-axis a, mm"}
  wound_b_mm: {type: number, default: 6, min: 0.5, max: 40, doc: "crater semi-axis b, mm"}
  wound_angle_deg: {type: number, default: 20, min: -180, max: 180, doc: "crater orientation"}
  wound_x_mm: {type: number, default: 2, min: -30, max: 30, doc: "crater centre x in the dome frame, mm"}
  wound_y_mm: {type: number, default: -1, min: -30, max: 30, doc: "crater centre y in the dome frame, mm"}
  wound_depth_mm: {type: number, default: 3, min: 0.1, max: 20, doc: "maximum crater depth below the dome, mm"}
  wound_exponent: {type: number, default: 4, min: 2, max: 20, doc: "crater profile 1 - rho^n (higher = steeper walls)"}
  skin_sto2: {type: number, default: 0.7, min: 0, max: 1, doc: "skin StO2"}
  skin_thb_uM: {type: number, default: 35, min: 0, max: 500, doc: "skin total haemoglobin, uM"}
  skin_melanin: {type: number, default: 0.02, min: 0, max: 0.5, doc: "epidermal melanin volume fraction"}
  wound_sto2: {type: number, default: 0.55, min: 0, max: 1, doc: "wound-bed StO2"}
  wound_thb_uM: {type: number, default: 90, min: 0, max: 500, doc: "wound-bed total haemoglobin, uM"}
  wound_scatter: {type: number, default: 0.7, min: 0.05, max: 5, doc: "wound-bed scattering relative to skin"}

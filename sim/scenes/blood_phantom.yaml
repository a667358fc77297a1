name: blood_phantom
description: >-
  Tissue-simulating blood phantom (paper 2.4.3): milk + 4.3% blood in a 60 ml tube placed tilted in the
  field, uniform StO2. Seven recipes add 0, 0.1, 0.15, 0.15, 0.20, 0.25, 0.30 ml of sodium hydrosulfite
  (25 mg/ml); each dose is applied to a fresh phantom, the O2 mass balance gives pO2 and the Severinghaus
  curve gives StO2 (docs/sim-rig.md). recipe=0 renders all seven as separate shots.
builder: blood_phantom
spectral: true
params:
  recipe: {type: integer, default: 0, min: 0, max: 7, doc: "recipe 1..7, or 0 for all seven"}
  doses_ml: {type: text, default: "0,0.1,0.15,0.15,0.20,0.25,0.30", doc: "hydrosulfite volumes of the recipes, ml"}
  efficiency: {type: number, default: 1.0, min: 0, max: 1, doc: "fraction of dithionite that consumes O2"}
  temperature_c: {type: number, default: 37, min: 0, max: 45, doc: "phantom temperature (the probe reads pO2 at it)"}
  volume_ml: {type: number, default: 60, min: 1, max: 1000, doc: "phantom volume, ml"}
  thb_uM: {type: number, default: 99, min: 0, max: 3000, doc: "haemoglobin (tetramer), uM"}
  mus_prime_500_per_cm: {type: number, default: 18, min: 0.1, max: 500, doc: "reduced scattering of the milk mixture at 500 nm, 1/cm"}
  mus_power: {type: number, default: 0.9, min: 0, max: 4, doc: "scattering power law exponent"}
  radius_mm: {type: number, default: 14, min: 2, max: 50, doc: "tube outer radius, mm"}
  length_mm: {type: number, default: 100, min: 10, max: 300, doc: "tube length, mm"}
  angle_deg: {type: number, default: 30, min: -180, max: 180, doc: "tube axis angle in the image plane"}
  tilt_deg: {type: number, default: 8, min: -45, max: 45, doc: "tube axis tilt in depth"}
  specular_f0: {type: number, default: 0.05, min: 0, max: 1, doc: "polycarbonate wall Fresnel reflectance at normal incidence"}
  specular_exponent: {type: number, default: 150, min: 1, max: 5000, doc: "wall gloss (Blinn-Phong exponent)"}
  surface_texture_contrast: {type: number, default: 0, min: 0, max: 0.5, doc: "albedo mottling of the tube's surface (undissolved milk powder, a scuffed wall), relative; 0 = perfectly smooth. Passive stereo needs it: a smooth tube's only texture is its highlights, which move with the viewpoint"}

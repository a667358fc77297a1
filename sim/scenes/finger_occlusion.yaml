name: finger_occlusion
description: >-
  Fingers under arterial occlusion (paper 2.4.4): three fingers on a black cloth; 1 min baseline, 2 min
  cuff occlusion (> 180 mmHg), 4 min reperfusion with reactive hyperaemia. StO2(t) and tHb(t) follow the
  documented time course (docs/sim-rig.md); the scene time is the time since the scene was loaded. Truth:
  per-pixel StO2 and the ROI course sampled every second.
builder: fingers
spectral: true
params:
  time_s: {type: text, default: "30,150,200,400", doc: "scene times rendered by mvhsi sim render, s (comma-separated)"}
  baseline_s: {type: number, default: 60, min: 0, max: 3600, doc: "baseline duration, s"}
  occlusion_s: {type: number, default: 120, min: 0, max: 3600, doc: "occlusion duration, s"}
  reperfusion_s: {type: number, default: 240, min: 0, max: 3600, doc: "reperfusion duration, s"}
  sto2_baseline: {type: number, default: 0.75, min: 0.3, max: 0.95, doc: "baseline StO2"}
  sto2_floor: {type: number, default: 0.25, min: 0, max: 0.9, doc: "asymptotic StO2 under occlusion"}
  tau_desat_s: {type: number, default: 240, min: 10, max: 3600, doc: "desaturation time constant, s"}
  tau_up_s: {type: number, default: 8, min: 1, max: 300, doc: "re-saturation time constant after release, s"}
  tau_recovery_s: {type: number, default: 75, min: 5, max: 1000, doc: "return-to-baseline time constant, s"}
  overshoot: {type: number, default: 0.12, min: 0, max: 0.3, doc: "hyperaemic StO2 peak above baseline"}
  thb_uM: {type: number, default: 40, min: 1, max: 500, doc: "baseline total haemoglobin, uM"}
  melanin: {type: number, default: 0.02, min: 0, max: 0.5, doc: "epidermal melanin volume fraction"}
  spatial_sd: {type: number, default: 0.015, min: 0, max: 0.2, doc: "rms spatial StO2 variation over the skin"}

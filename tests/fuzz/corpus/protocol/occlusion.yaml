# The paper's in-vivo experiment (J. Biomed. Opt. 21(1) 016012, §2.4.4): fingers in the field, a pressure
# cuff on the upper arm. 1 min baseline, the cuff inflated above 180 mmHg for 2 min, 4 min reperfusion with
# the reactive hyperaemia; imaged throughout. Schema: docs/protocols.md.
schema: mvhsi.protocol/1
name: occlusion
title: Arterial occlusion test (baseline 1 min, occlusion 2 min, reperfusion 4 min)
description: >-
  Vascular occlusion test of the fingers: StO2 at rest, its fall while the cuff holds the arterial inflow,
  and the hyperaemic overshoot and recovery after release (paper §2.4.4, Fig. 13).

defaults:                     # every stage's captures, unless the stage says otherwise
  wavelengths_nm: [520, 540, 560, 576, 600]
  exposure_s: 0.2
  mode: lctf                  # VariSpec LCTF + broadband lamp, as in the paper's in-vivo setup
  content: full               # five-view DSLR shot + cube: 3-D snapshots in every stage

suspenders:
  device_lost: {check_interval_s: 2}
  ambient_light: {trip_dn: 150, resume_dn: 100, exposure_s: 0.1}
  motion: {trip_px: 3, resume_px: 1, settle_count: 2}

simulation:                   # simulated rigs: the fingers follow the paper's time course from the run's start
  scene: finger_occlusion

stages:
  - name: references
    kind: reference           # white + dark frames for the oximetry of every later capture
    prompt: Place the white reference tile under the mirror tube, then acknowledge.
  - name: baseline
    prompt: Remove the tile, rest the subject's fingers in the field (cuff on the upper arm, deflated), then acknowledge.
    duration_s: 60
    cadence_s: 10
    suspenders: [device_lost, ambient_light, motion]
  - name: occlusion
    prompt: Inflate the cuff above 180 mmHg now, then acknowledge.
    duration_s: 120
    cadence_s: 10
    resumable: false          # the tissue desaturates whatever the rig does: its clock cannot be held
    suspenders: [device_lost, ambient_light, motion]
  - name: reperfusion
    prompt: Release the cuff now, then acknowledge.
    duration_s: 240
    cadence_s: 10
    resumable: false          # the hyperaemia runs its course: a pause would lose the peak
    suspenders: [device_lost, ambient_light, motion]

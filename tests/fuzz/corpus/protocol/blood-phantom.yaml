# The paper's phantom experiment (J. Biomed. Opt. 21(1) 016012, §2.4.3): a tube of milk + blood tilted in the
# field, its oxygenation lowered recipe by recipe with sodium hydrosulfite (0, 0.1, 0.15, 0.15, 0.20, 0.25,
# 0.30 ml), imaged with the OL490 tunable light source. Schema: docs/protocols.md.
schema: mvhsi.protocol/1
name: blood-phantom
title: Blood phantom series (7 recipes)
description: >-
  Seven phantoms of decreasing oxygenation; each is sealed, stirred and placed before its captures. Compare
  the mean StO2 of the tube with the fibre-optic pO2 reading (paper Fig. 12).

defaults:
  wavelengths_nm: [520, 540, 560, 576, 600]
  exposure_s: 0.2
  mode: ol490                 # the OL490 agile light source, no filter, as in the paper's phantom setup
  content: full

suspenders:
  device_lost: {check_interval_s: 2}
  ambient_light: {trip_dn: 150, resume_dn: 100, exposure_s: 0.1}
  motion: {trip_px: 3, resume_px: 1, settle_count: 2}

stages:
  - name: references
    kind: reference
    prompt: Place the white reference tile under the mirror tube, then acknowledge.
  - name: recipe-1
    prompt: "Recipe 1: fresh phantom, no sodium hydrosulfite. Seal, stir, place the tube in the field, then acknowledge."
    count: 3
    cadence: fastest
    simulation: {scene: blood_phantom, params: {recipe: "1"}}
  - name: recipe-2
    prompt: "Recipe 2: fresh phantom + 0.10 ml sodium hydrosulfite. Seal, stir, place the tube, then acknowledge."
    count: 3
    cadence: fastest
    simulation: {scene: blood_phantom, params: {recipe: "2"}}
  - name: recipe-3
    prompt: "Recipe 3: fresh phantom + 0.15 ml sodium hydrosulfite. Seal, stir, place the tube, then acknowledge."
    count: 3
    cadence: fastest
    simulation: {scene: blood_phantom, params: {recipe: "3"}}
  - name: recipe-4
    prompt: "Recipe 4: fresh phantom + 0.15 ml sodium hydrosulfite (repeat of recipe 3). Seal, stir, place the tube, then acknowledge."
    count: 3
    cadence: fastest
    simulation: {scene: blood_phantom, params: {recipe: "4"}}
  - name: recipe-5
    prompt: "Recipe 5: fresh phantom + 0.20 ml sodium hydrosulfite. Seal, stir, place the tube, then acknowledge."
    count: 3
    cadence: fastest
    simulation: {scene: blood_phantom, params: {recipe: "5"}}
  - name: recipe-6
    prompt: "Recipe 6: fresh phantom + 0.25 ml sodium hydrosulfite. Seal, stir, place the tube, then acknowledge."
    count: 3
    cadence: fastest
    simulation: {scene: blood_phantom, params: {recipe: "6"}}
  - name: recipe-7
    prompt: "Recipe 7: fresh phantom + 0.30 ml sodium hydrosulfite. Seal, stir, place the tube, then acknowledge."
    count: 3
    cadence: fastest
    simulation: {scene: blood_phantom, params: {recipe: "7"}}

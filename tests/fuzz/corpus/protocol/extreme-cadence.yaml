schema: mvhsi.protocol/1
name: x
stages:
  - name: a
    duration_s: 1e308
    cadence_s: 1e-308

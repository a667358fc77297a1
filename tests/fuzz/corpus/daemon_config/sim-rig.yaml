# The fully simulated rig of the paper (J. Biomed. Opt. 21(1) 016012): Pentax K-x behind the mirror tube,
# Hamamatsu C4742-80-12AG CCD, CRi VariSpec LCTF with a broadband lamp, OL490 agile light source.
# mvhsid's default configuration. Every key is documented in docs/daemon.md and docs/drivers.md.
rig:
  name: simulated-rig
  description: fully simulated multiview hyperspectral rig

simulation:
  renderer: auto          # auto = the physically based "rig" renderer when built, else "synthetic"
  seed: 1
  scene: wound_model      # what the simulated cameras see (`mvhsi sim scenes`); LoadScene RPC changes it
  zero_latency: false     # true: devices never wait (tests, benchmarks)

devices:
  dslr:
    backend: sim
    width: 4288
    height: 2848
    bit_depth: 8
    iso: 200
    shutter_s: 0.0167
    aperture_f: 8
    shutter_lag_ms: 80
    transfer_ms: 1200
  ccd:
    backend: sim
    width: 1344
    height: 1024
    bit_depth: 12
    readout_ms: 110
    sensor_temperature_c: -30
  lctf:
    backend: sim
    min_nm: 400
    max_nm: 720
    fwhm_nm: 7
    settle_ms: 50
  lamp:
    backend: sim
    colour_temperature_k: 3200
    switching_ms: 300
  ol490:
    backend: sim
    min_nm: 380
    max_nm: 780
    resolution_nm: 2
    switching_ms: 50
  trigger:
    backend: sim

sequencer:
  wavelengths_nm: [520, 540, 560, 576, 600]
  exposure_s: 0.2
  mode: lctf
  ol490_bandwidth_nm: 2
  white_exposure_scale: 0.25

storage:
  reserve_mb: 200

processing:
  enabled: true
  # command: ["mvhsi", "fuse", "{capture_dir}", "--out", "{out_dir}", "--progress", "json"]   (the default;
  #   with a rig calibration it gets "--rig", "{rig}" — a command given here must use {rig} itself)
  # rig: /var/lib/mvhsi/calibration/rig.yml   (`mvhsi calibrate stereo` output; or mvhsid --rig)
  timeout_s: 600
  nice: 10

preview:
  max_fps: 5

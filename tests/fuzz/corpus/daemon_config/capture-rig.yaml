# The small simulated rig tests/fixtures/captures-v0.1.0 was taken on (make_capture_fixture.sh): frames an
# tenth (CCD) and a sixteenth (DSLR) of the real size, the five default bands, short device delays.
rig: {name: fixture-rig}
simulation: {renderer: synthetic, seed: 5}
devices:
  dslr: {backend: sim, width: 268, height: 178, transfer_ms: 20, shutter_lag_ms: 10}
  ccd: {backend: sim, width: 128, height: 96, readout_ms: 10}
  lctf: {backend: sim, settle_ms: 10}
  lamp: {backend: sim, switching_ms: 10}
  ol490: {backend: sim, switching_ms: 10}
  trigger: {backend: sim}
sequencer: {wavelengths_nm: [520, 540, 560, 576, 600], exposure_s: 0.05}
storage: {reserve_mb: 1}
processing: {timeout_s: 120}

# Simulated rig for the Python client test: small frames, short device delays.
rig: {name: python-test-rig}
simulation: {renderer: synthetic, seed: 9}
devices:
  dslr: {backend: sim, width: 640, height: 426, transfer_ms: 50, shutter_lag_ms: 10}
  ccd: {backend: sim, width: 336, height: 256, readout_ms: 20}
  lctf: {backend: sim, settle_ms: 10}
  ol490: {backend: sim, switching_ms: 10}
  lamp: {backend: sim, switching_ms: 10}
  trigger: {backend: sim}
storage: {reserve_mb: 1}

sequencer:
  wavelengths_nm: [520, "x", 1e400]
  exposure_s: -1
server:
  max_streams: 99999999999999999999
devices:
  ccd: {backend: sim, width: 0}

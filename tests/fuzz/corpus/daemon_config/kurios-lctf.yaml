# A rig with a real Thorlabs Kurios LCTF (LCTF mode), every other device simulated. The backend speaks the
# controller's command line (docs/drivers/kurios.md) but has met only its simulator, never a filter. Every
# key of the filter is documented there; the simulated devices' keys are in docs/drivers.md.
rig:
  name: kurios-lctf
  description: real Kurios LCTF on its USB virtual COM port, the rest of the rig simulated

simulation:
  renderer: auto
  seed: 1
  scene: wound_model
  zero_latency: false

devices:
  dslr: {backend: sim}
  ccd: {backend: sim, readout_ms: 110}
  lctf:
    backend: kurios
    port: /dev/serial/by-id/usb-Thorlabs_Kurios_M00412345-if00   # `ls /dev/serial/by-id/`; 115200 8N1
    bandwidth: wide        # wide, medium or narrow (BW=); the KURIOS-VB1 has all three
    fwhm_nm: 35            # required: the passband FWHM of this head in this mode (its data sheet)
    peak_transmission: 0.4
    settle_ms: 50          # the controller reports no settling: take the data sheet's switching time
    answer_timeout_ms: 1000
    ready_timeout_s: 300   # bound of the wait through "initialising" and "warming up" (ST?) at open
    sequence_step_ms: 50   # SS= time interval of a loaded sequence (used by its internal-clock mode only)
    # min_nm / max_nm: only until open(): the controller's SP? answer gives the head's range.
  lamp: {backend: sim, colour_temperature_k: 3200, switching_ms: 300}
  trigger: {backend: sim}

sequencer:
  mode: lctf
  wavelengths_nm: [520, 540, 560, 576, 600]
  exposure_s: 0.2

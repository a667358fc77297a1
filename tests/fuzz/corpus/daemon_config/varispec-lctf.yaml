# A rig with a real CRi VariSpec LCTF (LCTF mode), every other device simulated. The backend speaks the
# controller's serial protocol (docs/drivers/varispec.md) but has met only its simulator, never a filter.
# Every key of the filter is documented there; the simulated devices' keys are in docs/drivers.md.
rig:
  name: varispec-lctf
  description: real VariSpec LCTF on its USB virtual COM port, the rest of the rig simulated

simulation:
  renderer: auto
  seed: 1
  scene: wound_model
  zero_latency: false

devices:
  dslr: {backend: sim}
  ccd: {backend: sim, readout_ms: 110}
  lctf:
    backend: varispec
    # The controller's FTDI USB adapter. A /dev/serial/by-id/ name survives replugging and reboots, where
    # /dev/ttyUSB0 may change; `ls /dev/serial/by-id/` lists the adapters.
    port: /dev/serial/by-id/usb-FTDI_FT232R_USB_UART_A1234567-if00-port0
    baud: 9600              # 9600 (the controller's default) or 115200 (if switched on the controller)
    fwhm_nm: 7              # passband FWHM of the model: the number in its name (VIS-07: 7 nm)
    peak_transmission: 0.4  # for processing: the filter's peak transmission (polarised light: see its sheet)
    settle_ms: 50           # the controller reports no settle time: ~50 ms VIS, up to 150 ms NIR or cold
    answer_timeout_ms: 600  # an answer later than this is a dead line (Micro-Manager uses 600 ms)
    init_timeout_s: 120     # bound of I1 (~30 s) + E1 (~12 s) when the controller asks for them at open
    # min_nm / max_nm: only until open(): the controller's V? answer gives the real range.
  lamp: {backend: sim, colour_temperature_k: 3200, switching_ms: 300}
  trigger: {backend: sim}

sequencer:
  mode: lctf
  wavelengths_nm: [520, 540, 560, 576, 600]
  exposure_s: 0.2

# A rig whose tunable source (the ol490 role: OL490 mode) is a real Newport/Oriel Cornerstone 130/260
# monochromator with its lamp; every other device is simulated. The backend speaks the monochromator's RS-232
# statements (docs/drivers/cornerstone.md) but has met only its simulator, never a monochromator. Every key
# of the source is documented there; the simulated devices' keys are in docs/drivers.md.
rig:
  name: cornerstone-source
  description: real Cornerstone monochromator as the tunable source, the rest of the rig simulated

simulation:
  renderer: auto
  seed: 1
  scene: wound_model
  zero_latency: false

devices:
  dslr: {backend: sim}
  ccd: {backend: sim, readout_ms: 110}
  ol490:
    backend: cornerstone
    # Its RS-232 port through a USB-serial adapter (9600 8N1; the B models' USB port is USBTMC, not serial).
    # A native port (/dev/ttyS0) works too, but systemd/mvhsid.service allows only ttyUSB and ttyACM devices:
    # add DeviceAllow=char-ttyS rw there for one.
    port: /dev/serial/by-id/usb-Prolific_Technology_Inc._USB-Serial_Controller-if00-port0
    baud: 9600
    line_end: lf            # lf (MCS260) or crlf (the B models' examples); answers always end CR LF
    min_nm: 400             # the range of the installed grating that this rig uses
    max_nm: 700
    bandwidth_nm: 10        # required: band FWHM = slit width × dispersion (e.g. 1.56 mm × 6.4 nm/mm)
    grating: 1              # GRAT 1 at open (0: leave as it is); a change takes seconds
    shutter_ms: 100         # shutter travel time (reported by nothing)
    move_settle_ms: 0       # extra wait after a move reports its arrival
    typical_move_ms: 500    # a planning figure for the sequencer (switchingTime)
    move_timeout_s: 120     # bound of one GOWAVE or GRAT (foxtrot's cornerstone260 driver: 120 s)
    answer_timeout_ms: 1000
    # White light for the DSLR shot of OL490 mode: GOWAVE 0 (zero order: the grating as a mirror). That
    # command is not in the manuals at hand: check it on the bench. With false, an OL490-mode capture stops
    # at the DSLR shot with an error that says so.
    zero_order_white: true
  trigger: {backend: sim}

sequencer:
  mode: ol490
  # ol490_bandwidth_nm: the sequencer asks for max(it, bandwidth_nm above): the slits fix the band.
  wavelengths_nm: [520, 540, 560, 576, 600]
  exposure_s: 0.2

# The paper's rig with a real GenICam camera (GigE Vision or USB3 Vision, through Aravis 0.8) as the spectral
# CCD; the DSLR, the filter, the light sources and the trigger stay simulated. As written it drives Aravis'
# GigE Vision simulator: run `arv-fake-gv-camera-0.8 -i 127.0.0.1` first. For a real camera change `camera`
# (and remove the ROI if the sensor is the size you want). Keys: docs/drivers/aravis.md; the rest of the file
# as in sim-rig.yaml (docs/daemon.md, docs/drivers.md). Nothing here has met a real camera yet.
rig:
  name: aravis-ccd
  description: GenICam camera through Aravis as the spectral CCD, the rest simulated

simulation:
  renderer: auto
  seed: 1
  scene: wound_model
  zero_latency: false

devices:
  ccd:
    backend: aravis
    # Which camera: its Aravis id ("Aravis-GV01", "Basler-21234567"), serial number, IP or MAC address, as
    # `arv-tool-0.8` lists them. An id or address opens at once; a bare serial costs one discovery (~1-2 s).
    camera: Aravis-GV01
    # Settings written at every open(), after every trigger, acquisition and auto feature has been reset
    # (a camera keeps its registers across clients: a TriggerMode left On would starve this one).
    exposure_s: 0.2          # ExposureTime (or ExposureTimeAbs), in µs on the camera; the camera's range applies
    gain: 1                  # linear, 1 = unity; see gain_scale / gain_raw_per_unit
    binning: 1               # 1, 2, 4 or 8 (BinningHorizontal = BinningVertical)
    bit_depth: 16            # 16 → Mono16; 12 → Mono12, Mono12p or Mono12Packed; 8 → Mono8
    trigger: software        # software (TriggerSoftware) | hardware (trigger_line) | free_run (TriggerMode Off)
    roi_x: 0                 # region of interest in unbinned sensor pixels (OffsetX/Y, Width/Height);
    roi_y: 0                 #   0 width and height = the whole sensor. 1344x1024 is the paper's C4742-80 CCD,
    roi_width: 1344          #   cut from the simulator's 2048x2048 sensor
    roi_height: 1024
    trigger_line: Line0      # TriggerSource when trigger is hardware
    trigger_activation: RisingEdge  # TriggerActivation: RisingEdge | FallingEdge | LevelHigh | LevelLow
    trigger_delay_s: 0       # TriggerDelay (or TriggerDelayAbs) for hardware; > 0 needs the camera to have it
    frame_rate_hz: 0         # AcquisitionFrameRate for free_run; 0 leaves the camera's own
    gain_scale: db           # how the camera's "Gain" reads: db (SFNC) or linear; dB = 20·log10(gain)
    gain_raw_per_unit: 1     # cameras with only "GainRaw": raw = min + (gain - 1) · this (vendor specific)
    # GigE Vision streaming.
    packet_socket: auto      # auto: Aravis' AF_PACKET receive only with CAP_NET_RAW; off: plain UDP; on: force
    packet_size: 0           # GVSP packet bytes; 0 negotiates the largest the path carries (jumbo frames)
    packet_resend: true      # ask the camera to resend missing packets
    packet_timeout_us: 0     # 0 = Aravis' default before a missing packet is requested again
    frame_retention_us: 0    # 0 = Aravis' default time an incomplete frame is kept
    buffer_count: 8          # the least stream buffers a free-run acquisition gets (triggered: 2)
    close_timeout_ms: 1000   # close() waits at most this for Aravis to let go of a dead camera
    sensor_width: 0          # what the daemon reports before the camera was first opened (0 = unknown)
    sensor_height: 0
    model: GenICam camera (Aravis)  # shown until open() reads the camera's own vendor and model
    fake_interface: false    # true: also look in Aravis' in-process Fake interface (camera Fake_1; tests)
    # Vendor features this backend does not know, written at open() in this order before the settings
    # above ("execute" runs a command). A feature the camera lacks fails open() naming it.
    features: {}
    # features:
    #   GevSCPD: 2000          # inter-packet delay in ticks: spreads a frame's packets on a busy network
    #   UserSetSelector: Default
    #   UserSetLoad: execute   # back to the factory settings before everything above
  dslr:
    backend: sim
    width: 4288
    height: 2848
    bit_depth: 8
  lctf:
    backend: sim
    min_nm: 400
    max_nm: 720
    fwhm_nm: 7
    settle_ms: 50
  lamp:
    backend: sim
  ol490:
    backend: sim
  trigger:
    backend: sim

sequencer:
  wavelengths_nm: [520, 540, 560, 576, 600]
  exposure_s: 0.2
  mode: lctf

storage:
  reserve_mb: 200

processing:
  enabled: true
  timeout_s: 600

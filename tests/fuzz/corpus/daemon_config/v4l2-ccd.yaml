# The paper's rig with a V4L2 camera (UVC or a scientific USB camera with a V4L2 driver) as the spectral
# camera; the DSLR, the filter, the light sources and the trigger stay simulated. V4L2 has no software
# trigger: the camera free-runs (docs/drivers/v4l2.md says what a capture can do with it). Keys: the same page; the
# rest of the file as in sim-rig.yaml (docs/daemon.md, docs/drivers.md). Nothing here has met a real camera.
rig:
  name: v4l2-ccd
  description: V4L2 camera as the spectral CCD, the rest simulated

simulation:
  renderer: auto
  seed: 1
  scene: wound_model
  zero_latency: false

devices:
  ccd:
    backend: v4l2
    # The capture node. /dev/v4l/by-id/usb-<vendor>_<model>_<serial>-video-index0 names the same camera after
    # replugging; /dev/videoN may change. `v4l2-ctl --list-devices` lists them (a UVC camera also has a
    # metadata node, which this backend refuses).
    camera: /dev/video0
    pixel_format: auto       # auto: from bit_depth (16 → Y16, 12 → Y12, 8 → GREY, else the luma of YUYV); or
                             #   Y16 | Y12 | GREY | YUYV to insist on one
    bit_depth: 16            # 8, 12 or 16: must be one the camera offers (the error lists them)
    exposure_s: 0.2          # V4L2_CID_EXPOSURE_ABSOLUTE (100 µs steps) with auto exposure off
    gain: 1                  # linear; V4L2_CID_GAIN = min + (gain - 1) · gain_raw_per_unit
    gain_raw_per_unit: 1     # the driver's gain unit is its own: check it on the bench
    binning: 1               # V4L2 has no standard binning: only 1
    trigger: free_run        # the only mode V4L2 has
    roi_x: 0                 # region of interest, cut from the full frame on the host; 0 width and height =
    roi_y: 0                 #   the whole frame (the largest size of the chosen format)
    roi_width: 0
    roi_height: 0
    buffer_count: 4          # the least mmap buffers an acquisition gets
    sensor_width: 0          # what the daemon reports before the camera was first opened (0 = unknown)
    sensor_height: 0
    model: V4L2 camera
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

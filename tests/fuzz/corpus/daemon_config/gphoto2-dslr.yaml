# A real DSLR through libgphoto2 as the multiview camera, the rest of the rig simulated. Nothing here has met
# a real camera: docs/drivers/gphoto2.md says what was tested and what needs a bench. Every key below is
# listed there; `gphoto2 --auto-detect`, `--list-config` and `--get-config NAME` show what to put in them.
rig:
  name: gphoto2-dslr
  description: real DSLR (libgphoto2), simulated CCD, LCTF, lamp, OL490

simulation:
  renderer: auto
  seed: 1
  scene: wound_model

devices:
  dslr:
    backend: gphoto2
    # The camera as libgphoto2's abilities list names it (`gphoto2 --list-cameras`) and its port; leave both
    # empty to take the one camera autodetect finds. A Pentax K-x (pentax camlib, USB mass-storage mode) is
    # not in that list: give camera: "Pentax K20D" (any pentax camlib entry: the camlib identifies the body
    # itself) and port: "usbscsi:/dev/mvhsi-pentax" (systemd/udev/70-mvhsi.rules makes that link).
    camera: ""                 # e.g. "Canon EOS 600D", "Nikon DSC D7000", "Pentax K20D"
    port: ""                   # e.g. "usb:001,005", "usbscsi:/dev/sg1", "disk:/srv/pictures"
    capture_mode: capture      # capture | trigger | external (shutter released elsewhere; files awaited in folder)
    folder: /                  # external mode: the camera folder new files appear in
    # Config widgets and the values written to them (differ per camlib and maker; empty name = leave as is).
    iso_widget: iso
    shutter_widget: shutterspeed
    aperture_widget: aperture  # Nikon and other ptp2 cameras: f-number
    format_widget: imageformat # Nikon: imagequality
    format_jpeg: "Large Fine JPEG"        # Nikon "JPEG Fine"; pentax camlib "JPEG"
    format_raw: "RAW + Large Fine JPEG"   # Nikon "NEF+Fine"; pentax camlib "RAW+JPEG"
    delete_from_card: false    # true: each picture is deleted from the card once downloaded
    capture_timeout_ms: 30000  # trigger/external: until the first file arrives
    event_drain_ms: 3000       # after the first file, for the rest of a RAW+JPEG shot
    poll_ms: 200               # external mode: how often the folder is listed
    width: 4288                # image size reported until the first picture (then the JPEG's)
    height: 2848
    iso: 200                   # initial settings, snapped to the camera's choices at open()
    shutter_s: 0.0167
    aperture_f: 8
    raw: false                 # true: also keep the camera's raw file (format_raw)
  ccd:
    backend: sim
  lctf:
    backend: sim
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

# Real GPIO trigger lines through libgpiod, the rest of the rig simulated. Nothing here has met a real board:
# docs/drivers/gpiod.md says what was tested and what needs a bench. `gpiodetect` lists the chips and
# `gpioinfo CHIP` their lines (offset, kernel name, consumer).
rig:
  name: gpiod-trigger
  description: real GPIO trigger lines (libgpiod), simulated cameras, filter and light sources

simulation:
  renderer: auto
  seed: 1
  scene: wound_model

devices:
  dslr:
    backend: sim
  ccd:
    backend: sim
  lctf:
    backend: sim
  lamp:
    backend: sim
  ol490:
    backend: sim
  trigger:
    backend: gpiod
    chip: gpiochip0        # name, /dev path, label or number, as gpiodetect lists it
    consumer: mvhsid       # the name gpioinfo shows for the lines the daemon holds
    lines:
      # name: the line's role; direction: output | input; offset (on the chip) or line (the kernel's name);
      # active_low: logical "active" is electrical low; bias: as-is | disabled | pull-up | pull-down;
      # drive (outputs): push-pull | open-drain | open-source; edges (inputs): rising | falling | both.
      - {name: dslr_shutter, direction: output, offset: 17}
      - {name: ccd_trigger, direction: output, offset: 27}
      - {name: lctf_sync, direction: output, offset: 22, active_low: true}  # VariSpec TTL sync: falling edge
      - {name: ccd_exposure_active, direction: input, offset: 23, bias: pull-down, edges: both}

sequencer:
  wavelengths_nm: [520, 540, 560, 576, 600]
  exposure_s: 0.2
  mode: lctf

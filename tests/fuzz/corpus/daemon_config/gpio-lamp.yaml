# The broadband lamp of LCTF mode on a GPIO relay, the rest of the rig simulated. Nothing here has met a real
# relay: docs/drivers/lamps.md says what was tested and what needs a bench. A lamp the operator switches by
# hand is `backend: manual` (commented out below): the daemon then asks for each switch and waits for it.
rig:
  name: gpio-lamp
  description: broadband lamp on a GPIO relay, simulated cameras, filter, OL490 and trigger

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
    backend: gpio
    chip: gpiochip0            # name, /dev path, label or number, as gpiodetect lists it
    offset: 5                  # the relay's line on the chip, or line: NAME (the kernel's name)
    active_low: false          # true for relay boards that switch on a low input
    drive: push-pull           # push-pull | open-drain | open-source
    consumer: mvhsid
    model: "Halogen ring light 150 W on a relay"
    warmup_ms: 2000            # from switching on to a stable output (measure it: the lamp cannot say)
    cooldown_ms: 500           # from switching off to dark
    colour_temperature_k: 3200 # recorded as the emitted spectrum (a Planck spectrum)
  # lamp:
  #   backend: manual
  #   name: "the halogen ring light"   # how the operator's prompts call it
  #   model: "Halogen ring light 150 W"
  #   warmup_ms: 2000                  # after the operator acknowledges ON
  #   colour_temperature_k: 3200
  ol490:
    backend: sim
  trigger:
    backend: sim

sequencer:
  wavelengths_nm: [520, 540, 560, 576, 600]
  exposure_s: 0.2
  mode: lctf

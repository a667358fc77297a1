# Common parameters of the simulated rig. Every scene has all of them (override with k=v); a scene file
# changes defaults under `rig_defaults:`. Derivations of the geometry numbers: docs/sim-rig.md.
name: rig
params:
  seed: {type: integer, default: 1, min: 0, doc: "scene randomness (poses, textures)"}
  # --- DSLR (Pentax K-x, DA L 18-55 at 18 mm) ---
  dslr.width: {type: integer, default: 4288, min: 16, max: 20000, doc: "image width, px"}
  dslr.height: {type: integer, default: 2848, min: 16, max: 20000, doc: "image height, px"}
  dslr.pixel_pitch_mm: {type: number, default: 0.0055, min: 0.0005, max: 0.05, doc: "pixel pitch, mm"}
  dslr.focal_mm: {type: number, default: 18.0, min: 1, max: 500, doc: "principal distance (fx = focal/pitch), mm"}
  dslr.aspect: {type: number, default: 1.0, min: 0.5, max: 2, doc: "fy/fx"}
  dslr.cx_offset_px: {type: number, default: 12.3, min: -500, max: 500, doc: "principal point x minus image centre, px"}
  dslr.cy_offset_px: {type: number, default: -8.7, min: -500, max: 500, doc: "principal point y minus image centre, px"}
  dslr.skew: {type: number, default: 0.0, min: -50, max: 50, doc: "skew coefficient gamma, px"}
  dslr.k1: {type: number, default: -0.095, min: -1, max: 1, doc: "radial distortion k1"}
  dslr.k2: {type: number, default: 0.085, min: -1, max: 1, doc: "radial distortion k2"}
  dslr.p1: {type: number, default: 0.0002, min: -0.05, max: 0.05, doc: "tangential distortion p1"}
  dslr.p2: {type: number, default: -0.00015, min: -0.05, max: 0.05, doc: "tangential distortion p2"}
  dslr.k3: {type: number, default: -0.015, min: -1, max: 1, doc: "radial distortion k3"}
  dslr.iso: {type: integer, default: 200, min: 100, max: 6400, doc: "ISO of the shot"}
  dslr.shutter_s: {type: number, default: 0.1, min: 0.0001, max: 30, doc: "exposure time of the shot, s"}
  dslr.aperture_f: {type: number, default: 8.0, min: 1, max: 32, doc: "f-number of the shot"}
  dslr.output: {type: text, default: srgb8, choices: [srgb8, linear16], doc: "8-bit sRGB or 16-bit linear image"}
  dslr.defocus: {type: bool, default: true, doc: "thin-lens defocus"}
  dslr.focus_mm: {type: number, default: 0, min: 0, max: 10000, doc: "focus distance, mm (0 = the target plane)"}
  dslr.lens_blur_px: {type: number, default: 0.5, min: 0, max: 10, doc: "Gaussian sigma of lens aberrations, px"}
  dslr.diffraction: {type: bool, default: true, doc: "diffraction blur (sigma = 0.42 lambda N)"}
  dslr.noise: {type: bool, default: true, doc: "shot and read noise"}
  dslr.full_well_e: {type: number, default: 25000, min: 100, max: 1e6, doc: "full-well capacity, electrons"}
  dslr.read_noise_e: {type: number, default: 8, min: 0, max: 1000, doc: "read noise, electrons rms"}
  dslr.white_level: {type: number, default: 0.9, min: 0.001, max: 10, doc: "raw level of a 100% white at the reference point, ISO 200, 0.1 s, f/8 (fraction of full scale)"}
  dslr.vignetting: {type: bool, default: true, doc: "relative illumination falloff"}
  dslr.vignetting_power: {type: number, default: 2.5, min: 0, max: 8, doc: "falloff cos^p of the field angle"}
  dslr.bayer: {type: bool, default: false, doc: "RGGB mosaic and bilinear demosaic"}
  # --- Mirror tube ---
  tube.present: {type: bool, default: true, doc: "mirror tube in place (false: bare camera)"}
  tube.inner_mm: {type: number, default: 70, min: 5, max: 500, doc: "inner side of the square section, mm"}
  tube.length_mm: {type: number, default: 120, min: 5, max: 2000, doc: "mirror length, mm"}
  tube.camera_to_tube_mm: {type: number, default: 40.3, min: 0, max: 2000, doc: "camera centre to the near end, mm"}
  tube.reflectivity: {type: number, default: 0.92, min: 0.01, max: 1, doc: "mirror reflectivity (front-surface aluminium)"}
  tube.offset_x_mm: {type: number, default: 0.3, min: -20, max: 20, doc: "tube axis offset in x, mm"}
  tube.offset_y_mm: {type: number, default: -0.2, min: -20, max: 20, doc: "tube axis offset in y, mm"}
  tube.tilt_x_mrad: {type: number, default: 1.5, min: -100, max: 100, doc: "tube rotation about camera x, mrad"}
  tube.tilt_y_mrad: {type: number, default: -2.0, min: -100, max: 100, doc: "tube rotation about camera y, mrad"}
  tube.roll_mrad: {type: number, default: 3.0, min: -100, max: 100, doc: "tube rotation about its axis, mrad"}
  mirror.left.twist_mrad: {type: number, default: 1.2, min: -100, max: 100, doc: "left mirror rotation about the tube axis, mrad"}
  mirror.left.pitch_mrad: {type: number, default: -0.8, min: -100, max: 100, doc: "left mirror tilt toward the axis, mrad"}
  mirror.left.offset_mm: {type: number, default: 0.15, min: -10, max: 10, doc: "left mirror distance error, mm"}
  mirror.right.twist_mrad: {type: number, default: -0.6, min: -100, max: 100, doc: "right mirror rotation about the tube axis, mrad"}
  mirror.right.pitch_mrad: {type: number, default: 1.5, min: -100, max: 100, doc: "right mirror tilt toward the axis, mrad"}
  mirror.right.offset_mm: {type: number, default: -0.10, min: -10, max: 10, doc: "right mirror distance error, mm"}
  mirror.top.twist_mrad: {type: number, default: 0.9, min: -100, max: 100, doc: "top mirror rotation about the tube axis, mrad"}
  mirror.top.pitch_mrad: {type: number, default: 0.4, min: -100, max: 100, doc: "top mirror tilt toward the axis, mrad"}
  mirror.top.offset_mm: {type: number, default: 0.05, min: -10, max: 10, doc: "top mirror distance error, mm"}
  mirror.bottom.twist_mrad: {type: number, default: -1.3, min: -100, max: 100, doc: "bottom mirror rotation about the tube axis, mrad"}
  mirror.bottom.pitch_mrad: {type: number, default: -0.7, min: -100, max: 100, doc: "bottom mirror tilt toward the axis, mrad"}
  mirror.bottom.offset_mm: {type: number, default: -0.20, min: -10, max: 10, doc: "bottom mirror distance error, mm"}
  rig.max_bounces: {type: integer, default: 2, min: 1, max: 4, doc: "mirror bounces traced (2 gives the corner views)"}
  rig.reference_distance_mm: {type: number, default: 0, min: 0, max: 10000, doc: "distance of the reference white that sets the exposure scale, mm (0 = the target plane)"}
  rig.target_gap_mm: {type: number, default: 10, min: 0.5, max: 1000, doc: "target plane beyond the tube's far end, mm"}
  # --- Ring light ---
  light.radius_mm: {type: number, default: 28, min: 0.1, max: 200, doc: "mean radius of the ring light's LED annulus, mm"}
  light.width_mm: {type: number, default: 8, min: 0, max: 100, doc: "radial width of the LED annulus, mm"}
  light.z_offset_mm: {type: number, default: -1, min: -100, max: 0, doc: "ring plane relative to the tube's near end, mm"}
  light.emission_power: {type: number, default: 2, min: 0, max: 50, doc: "emission profile cos^n"}
  light.shadows: {type: bool, default: true, doc: "object shadows"}
  # --- Realism switches ---
  realism.clean: {type: bool, default: false, doc: "turn every realism effect off (defocus, blur, noise, vignetting, textures, specular)"}
  realism.specular: {type: bool, default: true, doc: "specular highlights on tissue"}
  realism.sss_blur: {type: bool, default: true, doc: "sub-surface scattering blur of skin texture"}
  realism.paper_grain: {type: bool, default: true, doc: "paper/print albedo texture of boards"}
  tissue.model: {type: text, default: monte-carlo, choices: [monte-carlo, diffusion], doc: "tissue reflectance model: white photon Monte Carlo (radiative transport, g 0.9, Fresnel boundary; independent of the oximetry calibration), or Farrell diffusion theory (34 % high where µa/µs′ = 0.2)"}
  realism.skin_texture: {type: bool, default: true, doc: "skin albedo texture"}
  board.grain_contrast: {type: number, default: 0.02, min: 0, max: 0.5, doc: "rms albedo contrast of paper grain/print texture"}
  # --- Spectral CCD (Hamamatsu C4742-80-12AG) ---
  ccd.width: {type: integer, default: 1344, min: 16, max: 10000, doc: "sensor width, px"}
  ccd.height: {type: integer, default: 1024, min: 16, max: 10000, doc: "sensor height, px"}
  ccd.pixel_pitch_mm: {type: number, default: 0.00645, min: 0.0005, max: 0.05, doc: "pixel pitch, mm"}
  ccd.focal_mm: {type: number, default: 16.0, min: 1, max: 500, doc: "nominal focal length of the CCD lens, mm"}
  ccd.scale: {type: number, default: 0.004, min: -0.2, max: 0.2, doc: "relative focal-length error (scale misalignment)"}
  ccd.cx_offset_px: {type: number, default: -6.2, min: -300, max: 300, doc: "principal point x minus centre, px"}
  ccd.cy_offset_px: {type: number, default: 4.1, min: -300, max: 300, doc: "principal point y minus centre, px"}
  ccd.k1: {type: number, default: -0.045, min: -1, max: 1, doc: "CCD lens radial distortion k1"}
  ccd.k2: {type: number, default: 0.02, min: -1, max: 1, doc: "CCD lens radial distortion k2"}
  ccd.shift_x_mm: {type: number, default: 0.35, min: -20, max: 20, doc: "CCD centre x in the DSLR frame, mm"}
  ccd.shift_y_mm: {type: number, default: -0.25, min: -20, max: 20, doc: "CCD centre y in the DSLR frame, mm"}
  ccd.shift_z_mm: {type: number, default: 1.2, min: -50, max: 50, doc: "CCD centre z in the DSLR frame, mm"}
  ccd.rot_x_mrad: {type: number, default: 1.5, min: -200, max: 200, doc: "CCD rotation about x, mrad"}
  ccd.rot_y_mrad: {type: number, default: -1.0, min: -200, max: 200, doc: "CCD rotation about y, mrad"}
  ccd.rot_z_mrad: {type: number, default: 8.0, min: -500, max: 500, doc: "CCD rotation about the optical axis, mrad"}
  ccd.f_number: {type: number, default: 4.0, min: 1, max: 32, doc: "CCD lens f-number"}
  ccd.defocus: {type: bool, default: true, doc: "thin-lens defocus of the CCD lens"}
  ccd.diffraction: {type: bool, default: true, doc: "CCD diffraction blur (sigma = 0.42 lambda N)"}
  ccd.lens_blur_px: {type: number, default: 0.4, min: 0, max: 10, doc: "CCD lens aberration blur sigma, px"}
  ccd.noise: {type: bool, default: true, doc: "shot, dark and read noise"}
  ccd.full_well_e: {type: number, default: 18000, min: 100, max: 1e6, doc: "full well, electrons"}
  ccd.read_noise_e: {type: number, default: 8, min: 0, max: 1000, doc: "read noise, electrons rms"}
  ccd.dark_e_per_s: {type: number, default: 0.1, min: 0, max: 1e5, doc: "dark current, electrons/pixel/s"}
  ccd.bias_dn: {type: number, default: 100, min: 0, max: 2000, doc: "offset at 12 bits, DN"}
  ccd.electrons_per_s_per_nm: {type: number, default: 50000, min: 1, max: 1e9, doc: "signal of a white at the reference point per nm of band (source 1, T=QE=1)"}
  ccd.vignetting: {type: bool, default: true, doc: "relative illumination falloff"}
  ccd.vignetting_power: {type: number, default: 3, min: 0, max: 8, doc: "falloff cos^p"}
  # --- Spectral acquisition (mvhsi sim render) ---
  spectral.mode: {type: text, default: lctf, choices: [lctf, ol490], doc: "LCTF + halogen lamp, or OL490 tunable source without filter"}
  spectral.wavelengths: {type: text, default: "520,540,560,576,600", doc: "band centres, nm (comma-separated)"}
  spectral.step_nm: {type: number, default: 0.5, min: 0.05, max: 1, doc: "passband integration step, nm (<= 1)"}
  spectral.exposure_s: {type: number, default: 0, min: 0, max: 60, doc: "exposure per band, s (0 = auto: white reference at ~70% of full scale)"}
  spectral.bit_depth: {type: integer, default: 12, min: 12, max: 16, doc: "12 or 16 bits"}
  spectral.binning: {type: integer, default: 1, min: 1, max: 8, doc: "binning 1, 2, 4 or 8"}
  spectral.gain: {type: number, default: 1, min: 0.1, max: 100, doc: "analogue gain"}
  lctf.fwhm_nm: {type: number, default: 7, min: 0.5, max: 50, doc: "LCTF passband FWHM, nm"}
  ol490.fwhm_nm: {type: number, default: 2, min: 0.5, max: 50, doc: "OL490 band FWHM, nm"}
  lamp.temperature_k: {type: number, default: 3100, min: 1000, max: 10000, doc: "halogen lamp colour temperature, K"}

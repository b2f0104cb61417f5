# Munk's canonical deep-water profile: a sound channel with its axis at 1300 m.
# PyRAM settings for this ocean: at the default solver settings (dr = 3 wavelengths, 8 Pade
# terms) the fields miss the steep bottom bounce and are 7-13 dB too lossy in the upper 300 m at
# 1-10 km. A scenario using it should set `fields: {solver: {dr_wavelengths: 2.0,
# pade_terms: 12}}` (within 0.35 dB of a full-wave reference, about 3x the cost): see
# docs/acoustics.md, "The PE against a full-wave reference".
name: munk
description: >-
  5000 m deep ocean with Munk's canonical profile (axis 1300 m, 1500 m/s); convergence zones
  about every 60 km; clay-silt abyssal seabed.
reference: >-
  Munk (1974), JASA 55, 220-226; parameters as in Jensen, Kuperman, Porter & Schmidt,
  Computational Ocean Acoustics (2nd ed., 2011), eq. (5.140). Seabed: Jensen et al. (2011)
  table 1.3 (silt / clay).
water_depth: 5000.0            # m, flat floor
sound_speed:
  kind: munk
  axis_depth: 1300.0           # m
  scale_depth: 1300.0          # m
  axis_speed: 1500.0           # m/s
  epsilon: 0.00737
seabed:
  sound_speed: 1550.0          # m/s
  density: 1.5                 # g/cm^3
  attenuation: 0.5             # dB/wavelength
volume_absorption: thorp

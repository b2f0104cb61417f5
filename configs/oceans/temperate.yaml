# Temperate mid-latitude ocean over a continental slope: surface mixed layer, main thermocline,
# deep isothermal layer. The mixed layer makes a surface duct, the thermocline bends sound down
# and leaves a shadow zone near the surface a few km out, so the carrier's depth choice matters.
name: temperate
description: >-
  2000 m deep temperate ocean, 60 m surface mixed layer (surface duct), thermocline to 400 m
  (1511 -> 1485 m/s), deep isothermal layer; silt seabed.
reference: >-
  Profile shape: Urick, Principles of Underwater Sound (3rd ed., 1983), fig. 5.6, and Jensen,
  Kuperman, Porter & Schmidt, Computational Ocean Acoustics (2nd ed., 2011), fig. 1.2.
  Pressure gradient 0.016-0.0165 1/s: isothermal value of Mackenzie (1981), JASA 70, 807.
  Seabed: silt, Jensen et al. (2011) table 1.3.
water_depth: 2000.0            # m, flat floor
sound_speed:
  kind: thermocline
  surface_speed: 1510.0        # m/s
  mixed_layer_depth: 60.0      # m
  mixed_layer_gradient: 0.016  # 1/s (isothermal, pressure only)
  thermocline_depth: 400.0     # m
  thermocline_bottom_speed: 1485.0  # m/s
  deep_gradient: 0.0165        # 1/s
seabed:
  sound_speed: 1575.0          # m/s
  density: 1.7                 # g/cm^3
  attenuation: 1.0             # dB/wavelength
volume_absorption: thorp

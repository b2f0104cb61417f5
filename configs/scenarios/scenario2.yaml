# Scenario 2 of the paper (section IV.B): two targets at 500 m and 100 m, states known, depth
# control only, cost 1/2 beta1 + 1/2 beta2 (the paper's alpha1 = alpha2 = 1/2). The joint
# 8-D chain is what the planner quantizes. Values not fixed by the paper as in scenario 1.
name: scenario2
description: Two known targets at 500 m and 100 m; depth control only; cost 1/2 C^W_1 + 1/2 C^W_2.
reference: Zhang et al., section IV.B (Fig. 5-7).
ocean: temperate                 # ducts and shadow zones: depth choice matters (configs/oceans)
time_step: 60.0                  # s, decision step T (paper: 1 min)
horizon_steps: 40                # controlled steps N (40 min: 25 km -> 1 km at 10 m/s)
prefix_steps: 0                  # the state is known: no filtering-only period
area: {x: [-20000.0, 60000.0], y: [-40000.0, 40000.0]}   # m, operating area
carrier:
  position: [0.0, 0.0, 300.0]    # m (x east, y north, z down); paper: 300 m depth
  speed: 5.0                     # m/s (about 10 kn), nominal course
  heading_deg: 90.0              # east, towards the target
  lattice:
    step: [0.0, 0.0, 25.0]       # m per step; 25 m/min is a gentle depth change for a submarine
    half_width: [0, 0, 2]        # L = (0, 0, 2): depth only, +-50 m per minute
  surface_margin: 20.0           # m, keep below periscope depth
  bottom_margin: 100.0           # m above the sea floor
  max_operating_depth: 600.0     # m, a typical test depth
  source_level: 130.0            # dB re 1 uPa^2 @ 1 m, the carrier's own radiated tonal
  radiated_frequency: 100.0      # Hz, distinct from the target tonal (see docs/scenarios.md)
targets:
  - name: T1
    depth: 500.0                 # m (paper)
    initial_mean: [25000.0, -5.0, 0.0, 0.0]   # (x, vx, y, vy): 25 km east, westbound 5 m/s
    initial_std: [0.0, 0.0, 0.0, 0.0]         # known initial state
    sigma_eps: 0.003             # m/s^2; position std grows to about 1.6 km over 40 min
    tonal_frequency: 300.0       # Hz, a machinery tonal
    source_level: 145.0          # dB re 1 uPa^2 @ 1 m in the tonal's band (FOM 85 dB)
  - name: T2
    depth: 100.0                 # m (paper)
    initial_mean: [18000.0, -3.0, 9000.0, -3.0]  # north-east, heading south-west at 4.2 m/s
    initial_std: [0.0, 0.0, 0.0, 0.0]
    sigma_eps: 0.003
    tonal_frequency: 300.0
    source_level: 145.0
sonar:                           # the carrier's passive sonar
  noise_level: 65.0              # dB re 1 uPa^2 in a 1 Hz band at 300 Hz (Wenz, sea state 3)
  directivity_index: 15.0        # dB, hull/towed array at 300 Hz
  detection_threshold: 10.0      # dB; figure of merit SL - (NL - DI) - DT = 85 dB
  bearing_std_deg: 1.0           # deg, bearing noise
  frequency_std_hz: 0.05         # Hz, frequency-line tracker noise
  require_detection: true        # no detection (SE <= 0), no measurement
target_sonar:                    # the target's sonar, for counter-detection (logged)
  noise_level: 70.0              # dB at 100 Hz (shipping noise)
  directivity_index: 10.0        # dB
  detection_threshold: 10.0      # dB; figure of merit 130 - 60 - 10 = 60 dB
cost: {kind: detection, weights: [0.5, 0.5]}   # c = 1/2 C^W_1 + 1/2 C^W_2 (paper)
reward_scale: 0.01               # reward = -0.01 * cost (dB)
state_source: "true"             # the state is known (paper)
fields:
  grid: {max_range: 40000.0, range_step: 50.0, max_depth: 1000.0, depth_step: 5.0}

# Scenario 3 of the paper (section IV.C): one target at 300 m on a rectilinear course, its state
# unknown: the carrier tracks it by bearing + frequency with a UKF. 0-22 min filtering only,
# with a right turn at 10 min and a left turn at 20 min (2 min each); then 3-D control, the
# planner replanning every 5 min, to the end of the 45 min mission. Cost C^W.
name: scenario3
description: One target at 300 m tracked by TMA (UKF); 22 min filtering with two turns, then 3-D control to 45 min; cost C^W.
reference: Zhang et al., section IV.C (Fig. 8-10).
ocean: temperate                 # ducts and shadow zones: depth choice matters (configs/oceans)
time_step: 60.0                  # s, decision step T (paper: 1 min)
horizon_steps: 23                # controlled steps: 22 -> 45 min (paper: a 45 min scenario)
prefix_steps: 22                 # filtering-only period 0-22 min, run inside reset (paper)
area: {x: [-20000.0, 60000.0], y: [-40000.0, 40000.0]}   # m, operating area
carrier:
  position: [0.0, 0.0, 200.0]    # m (x east, y north, z down)
  speed: 5.0                     # m/s (about 10 kn), nominal course
  heading_deg: 90.0              # east; the target comes from the east (paper Fig. 8)
  manoeuvres:                    # paper: right turn at 10 min, left turn at 20 min, 2 min each
    - {start_step: 10, duration_steps: 2, turn_rate_deg_per_step: 30.0}    # 60 deg to starboard
    - {start_step: 20, duration_steps: 2, turn_rate_deg_per_step: -30.0}   # and back
  lattice:
    step: [100.0, 100.0, 25.0]   # m per step east, north and in depth (paper: D1, D2, D3)
    half_width: [1, 1, 2]        # 3-D control (paper: L1, L2, L3 > 0): 3 x 3 x 5 = 45 moves
  surface_margin: 20.0           # m, keep below periscope depth
  bottom_margin: 100.0           # m above the sea floor
  max_operating_depth: 600.0     # m, a typical test depth
  source_level: 130.0            # dB re 1 uPa^2 @ 1 m, the carrier's own radiated tonal
  radiated_frequency: 100.0      # Hz, distinct from the target tonal (see docs/scenarios.md)
targets:
  - name: T1
    depth: 300.0                 # m (paper)
    initial_mean: [15000.0, -4.0, 6000.0, -1.0]   # 16 km east-north-east, heading west-south-west
    initial_std: [1000.0, 1.0, 1000.0, 1.0]       # the episode's target is drawn from this law
    sigma_eps: 0.001             # m/s^2: nearly rectilinear (paper)
    tonal_frequency: 300.0       # Hz, a machinery tonal
    source_level: 145.0          # dB re 1 uPa^2 @ 1 m in the tonal's band (FOM 85 dB)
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
cost: {kind: detection}          # c = C^W
reward_scale: 0.01               # reward = -0.01 * cost (dB)
state_source: tma                # the agent sees the TMA estimate, never the true state
tma:                             # the onboard UKF (bot_env/tma); measurement noise from `sonar`,
                                 # process noise from the target's sigma_eps (set tma.sigma_eps to override)
  prior_range_m: auto            # range along the first bearing: the target law (initial_mean,
                                 # initial_std, carried to the track's start) seen from the carrier
  prior_range_std_m: auto        # m: that law's spread along the line of sight (about 1 km here)
  prior_velocity: auto           # the target law's velocity (-4, -1) +- 1 m/s per axis, carried to
                                 # the track's start (zero: 0 +- prior_speed_std_mps)
  prior_speed_std_mps: 5.0       # m/s per axis, with prior_velocity: zero only
  prior_f0_std_hz: 2.0           # Hz, rest frequency around the first measured frequency
  kernel: numba                  # the run-time kernel (filterpy: the reference, slower)
  nis_window: 4                  # divergence test on the NIS of the last 4 updates (0: off)
  nis_false_alarm: 1.0e-8        # its tail probability: threshold chi2.isf(1e-8, 8) = 53.2
fields:
  grid: {max_range: 40000.0, range_step: 50.0, max_depth: 1000.0, depth_step: 5.0}

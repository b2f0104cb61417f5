# Scenario 2 of the paper (section IV.B): two targets at 500 m and 100 m, states known, depth
# control only, cost 1/2 beta1 + 1/2 beta2 (the paper's alpha1 = alpha2 = 1/2). The joint
# 8-D chain is what the planner quantizes. Everything else is scenario 1's: `base` deep-merges
# this file into scenarios/scenario1.yaml (lists, such as `targets`, are replaced whole).
base: scenario1
name: scenario2
description: Two known targets at 500 m and 100 m; depth control only; cost 1/2 C^W_1 + 1/2 C^W_2.
reference: Zhang et al., section IV.B (Fig. 5-7).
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
cost: {kind: detection, weights: [0.5, 0.5]}   # c = 1/2 C^W_1 + 1/2 C^W_2 (paper)

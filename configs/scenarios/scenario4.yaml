# Scenario 4 of the paper (section IV.D): scenario 3 with the detect-and-hide cost
# c = C^W f(C^S): hear the target while staying hard to hear. f = 1 below 80 dB, epsilon above
# 200 dB, linear between (paper eq. 9). The carrier's radiated tonal is at another frequency
# than the target's, otherwise reciprocity would make C^S = C^W (see docs/scenarios.md).
# Everything else is scenario 3's: `base` deep-merges this file into scenarios/scenario3.yaml.
base: scenario3
name: scenario4
description: As scenario 3 with the detect-and-hide cost C^W f(C^S).
reference: Zhang et al., section IV.D (Fig. 11-13).
cost: {kind: detect_and_hide, epsilon: 0.1, low_db: 80.0, high_db: 200.0}   # paper eq. 9

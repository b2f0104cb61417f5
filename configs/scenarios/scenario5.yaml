# Scenario 5 (not in the paper): scenario 4 where hiding matters. In scenario 4 the target's
# sonar has a figure of merit of 60 dB against the carrier's 100 Hz tonal, while the loss from
# carrier to target (C^S at 100 Hz) on the nominal course is 71-87 dB (5-95 %): the carrier is
# never heard and the detect-and-hide cost is a mild depth preference. Here the target listens
# as a modern towed-array submarine does, with narrowband (LOFAR) processing of the carrier's
# tonal, and the cost's hide factor falls from 1 to epsilon over the 10 dB above that figure of
# merit. The carrier (its 130 dB tonal at 100 Hz), the ocean, the target and the carrier's own
# sonar are scenario 4's. Reasons and the calibration: docs/scenarios.md (Scenario 5).
base: scenario4
name: scenario5
description: As scenario 4 with a towed-array target sonar (figure of merit 80 dB at 100 Hz) and a hide factor falling over the 10 dB above it.
reference: not in the paper; bot_env issue 15 ("a scenario where hiding matters").
target_sonar:                    # the target's passive sonar, listening for the carrier's 100 Hz tonal
  directivity_index: 18.0        # dB: a 500 m towed line array at broadside, 10 log10(2 L / lambda)
                                 # with lambda = 15 m at 100 Hz (Urick, ch. 3): 18.2 dB
  detection_threshold: -2.0      # dB re the noise in 1 Hz: energy detector 5 log10(d w / t) (Urick,
                                 # ch. 12) with d = 22.6 (Pd 0.5, Pfa 1e-6), a w = 1 Hz bin, t = 60 s
                                 # (one decision step); figure of merit 130 - 70 + 18 + 2 = 80 dB
cost: {high_db: 90.0}            # dB: f = 1 below 80 dB (the figure of merit: heard), epsilon above
                                 # 90 dB (10 dB of margin), linear between; low_db, epsilon: scenario 4's

name: step-yaw-esc
description: 5 deg yaw step from hover through the ESCs and BLDC motors with physical limits, in the paper's mean wind without its gusts
duration_s: 3.0
physics_rate_hz: 1000
actuator: esc
seed: 1
reference: {kind: steps, axis: yaw, times_s: [0.0], values: [5.0]}   # degrees
# Steady: gusts keep every preset 2-6 % (attitude) and 10 % (position) of the step off its
# target in the last second, so a 2 % settling band would time the gusts, not the loop
# (docs/tuning.md). The tracking flights (helix-esc, triangle-esc) keep the gusts.
wind:   # the mean of the paper's wind on helix-esc
  mean_force_n: [0.3, 0.2, 0.0]

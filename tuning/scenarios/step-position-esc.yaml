name: step-position-esc
description: 0.5 m north and 0.5 m east from hover at 2 m through the ESCs and BLDC motors, in the paper's mean wind without its gusts (the position loop's tuning step)
duration_s: 6.0
physics_rate_hz: 1000
actuator: esc
seed: 1
reference: {kind: point, start_ned_m: [0.0, 0.0, -2.0], target_ned_m: [0.5, 0.5, -2.0], time_s: 0.0}
# Steady: gusts keep every preset 2-6 % (attitude) and 10 % (position) of the step off its
# target in the last second, so a 2 % settling band would time the gusts, not the loop
# (docs/tuning.md). The tracking flights (helix-esc, triangle-esc) keep the gusts.
wind:   # the mean of the paper's wind on helix-esc
  mean_force_n: [0.3, 0.2, 0.0]

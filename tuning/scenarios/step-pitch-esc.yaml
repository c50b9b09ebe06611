name: step-pitch-esc
description: 5 deg pitch step from hover through the ESCs and BLDC motors with physical limits, in gusty wind
duration_s: 3.0
physics_rate_hz: 1000
actuator: esc
seed: 1
reference: {kind: steps, axis: pitch, times_s: [0.0], values: [5.0]}   # degrees
wind:   # the paper's gusty wind, as on helix-esc
  mean_force_n: [0.3, 0.2, 0.0]
  gust_force_std_n: 0.5
  gust_moment_std_nm: 0.005
  correlation_time_s: 2.0

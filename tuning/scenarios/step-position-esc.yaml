name: step-position-esc
description: 0.5 m north and 0.5 m east from hover at 2 m through the ESCs and BLDC motors, in gusty wind (the position loop's tuning step)
duration_s: 6.0
physics_rate_hz: 1000
actuator: esc
seed: 1
reference: {kind: point, start_ned_m: [0.0, 0.0, -2.0], target_ned_m: [0.5, 0.5, -2.0], time_s: 0.0}
wind:   # the paper's gusty wind, as on helix-esc
  mean_force_n: [0.3, 0.2, 0.0]
  gust_force_std_n: 0.5
  gust_moment_std_nm: 0.005
  correlation_time_s: 2.0

name: triangle-esc
description: curved triangle of eq. (57) in gusty wind, one period, flown through the ESCs and BLDC motors with physical limits
duration_s: 190.4
physics_rate_hz: 1000
actuator: esc
seed: 1
reference: {kind: triangle, amplitude_m: 6.0, rate_rad_s: 0.033, z_offset_m: -8.0}
wind:   # the paper's gusty wind, as on helix-esc
  mean_force_n: [0.3, 0.2, 0.0]
  gust_force_std_n: 0.5
  gust_moment_std_nm: 0.005
  correlation_time_s: 2.0
